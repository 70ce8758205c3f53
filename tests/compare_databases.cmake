# Two Cinema databases hold the same images: data.csv alike byte for byte,
# and each image within idiff's tolerance (two implementations of one
# computation may round a pixel on a silhouette the other way).
#   -DA=dir -DB=dir -DIDIFF=path
file(READ ${A}/data.csv a_csv)
file(READ ${B}/data.csv b_csv)
if(NOT a_csv STREQUAL b_csv)
  message(FATAL_ERROR "${A}/data.csv and ${B}/data.csv differ:\n${a_csv}\n${b_csv}")
endif()
file(STRINGS ${A}/data.csv lines)
list(POP_FRONT lines)
foreach(line IN LISTS lines)
  string(REGEX REPLACE ".*," "" image "${line}")
  # Exit code 0 is PASS, 1 WARN (within -failpercent); 2 and above fail.
  execute_process(COMMAND ${IDIFF} -fail 0.02 -failpercent 0.5 ${A}/${image} ${B}/${image}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 AND NOT rc EQUAL 1)
    message(FATAL_ERROR "${image} differs (idiff ${rc}):\n${out}${err}")
  endif()
endforeach()
list(LENGTH lines n)
message(STATUS "${n} images alike")
