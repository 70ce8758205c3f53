# Runs EXE on NP ranks and passes only if the job fails (exit code 3) and
# its output names the failing rank, the task and the error message.
string(REPLACE "|" ";" mpiexec "${MPIEXEC}")
execute_process(COMMAND ${mpiexec} ${NUMPROC_FLAG} ${NP} ${EXE}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 45)
set(all "${out}${err}")
if(rc EQUAL 0)
  message(FATAL_ERROR "the job succeeded although a task threw:\n${all}")
endif()
# 3 is the exit code of a run that failed while running (docs/RELIABILITY.md).
if(NOT rc EQUAL 3)
  message(FATAL_ERROR "exit code ${rc}, expected 3 (a failed run):\n${all}")
endif()
if(NOT all MATCHES "rank ${VICTIM}: collective task 'boom' failed: deliberate failure for the test")
  message(FATAL_ERROR "the failure message does not name rank, task and cause:\n${all}")
endif()
message(STATUS "job failed as expected (exit ${rc})")
