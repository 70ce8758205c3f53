# Runs one cinesched command line (CMD, a ;-list) and checks the outcome:
#   EXPECT_RC     exit code the command must return
#   EXPECT_REGEX  regular expressions (;-list) the combined output must match
#   NO_PATH       a path that must not exist afterwards (nothing written), nor
#                 its staging directories (NO_PATH.partial-*) or lock file
#   EXPECT_CSV, EXPECT_ROWS  a data.csv the command wrote and its row count
string(REPLACE "|" ";" CMD "${CMD}")
if(NO_PATH)  # what an earlier run of this test left would be mistaken for this run's
  file(GLOB stale "${NO_PATH}.partial-*" "${NO_PATH}.lock")
  file(REMOVE_RECURSE "${NO_PATH}" ${stale})
endif()
string(REPLACE "|" ";" EXPECT_REGEX "${EXPECT_REGEX}")
execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                TIMEOUT 120)
set(all "${out}${err}")
if(NOT rc STREQUAL "${EXPECT_RC}")
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_RC}:\n${all}")
endif()
foreach(re IN LISTS EXPECT_REGEX)
  if(NOT all MATCHES "${re}")
    message(FATAL_ERROR "output does not match '${re}':\n${all}")
  endif()
endforeach()
if(NO_PATH AND EXISTS "${NO_PATH}")
  message(FATAL_ERROR "'${NO_PATH}' was written although the command failed")
endif()
if(NO_PATH)
  file(GLOB left "${NO_PATH}.partial-*" "${NO_PATH}.lock")
  if(left)
    message(FATAL_ERROR "left behind after the command: ${left}")
  endif()
endif()
include(${CMAKE_CURRENT_LIST_DIR}/expect_csv_rows.cmake)
