# Included by the test scripts: with EXPECT_CSV set, the csv file there
# must have EXPECT_ROWS rows below its header (`all`: output for the message).
if(EXPECT_CSV)
  file(STRINGS ${EXPECT_CSV} lines)
  list(LENGTH lines n)
  math(EXPR rows "${n} - 1")
  if(NOT rows EQUAL EXPECT_ROWS)
    message(FATAL_ERROR "${EXPECT_CSV} has ${rows} rows, expected ${EXPECT_ROWS}:\n${all}")
  endif()
endif()
