# Installs the build tree into a scratch prefix, then configures, builds and
# runs a downstream project that uses find_package(cinesched).
#   -DBUILD= -DSOURCE= -DWORK= -DEXE=name [-DRUN="mpiexec|-n|2"] [-DARGS="a|b"]
#   [-DEXPECT_CSV=path -DEXPECT_ROWS=n]: data.csv at path must have n rows.
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -G Ninja
                        -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_BUILD_TYPE=Release
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "configuring ${SOURCE} failed:\n${out}${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK}/build RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "building ${SOURCE} failed:\n${out}${err}")
endif()
string(REPLACE "|" ";" run "${RUN}")
string(REPLACE "|" ";" args "${ARGS}")
execute_process(COMMAND ${run} ${WORK}/build/${EXE} ${args} RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "${EXE} failed (${rc}): ${out}${err}")
endif()
message(STATUS "${out}")
set(all "${out}${err}")
include(${CMAKE_CURRENT_LIST_DIR}/expect_csv_rows.cmake)
