include(${PROJECT_SOURCE_DIR}/cmake/mpi_test.cmake)
include(GoogleTest)

add_library(cinesched_mpi_test_main OBJECT mpi_test_main.cpp)
target_link_libraries(cinesched_mpi_test_main PUBLIC GTest::gtest MPI::MPI_CXX)

# cinesched_unit_test(name SOURCES ... DEPS ...): a plain GoogleTest binary.
function(cinesched_unit_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

# cinesched_mpi_test(name SOURCES ... DEPS ... NP n...): one binary, one ctest
# entry per rank count.
function(cinesched_mpi_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;NP" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} cinesched_mpi_test_main)
  foreach(np IN LISTS ARG_NP)
    add_mpi_test(${name} NP ${np} TARGET ${name})
  endforeach()
endfunction()

# --- render ---
cinesched_unit_test(render_test SOURCES render_test.cpp DEPS cinesched::render)

# --- composite ---
cinesched_mpi_test(composite_test SOURCES composite_test.cpp DEPS cinesched::composite
  NP 1 2 3 4 5 8)

# --- runtime ---
cinesched_unit_test(runtime_test SOURCES runtime_test.cpp DEPS cinesched::runtime)
cinesched_mpi_test(executor_test SOURCES executor_test.cpp DEPS cinesched::runtime NP 1 2 3 4)
add_executable(executor_failure executor_failure.cpp)
target_link_libraries(executor_failure PRIVATE cinesched::runtime)
# A task that throws on rank 2 of 4 must end the whole job promptly (not
# hang: the TIMEOUT would catch that), exit non-zero and name rank and task.
add_test(NAME executor_failure_np4
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:executor_failure> -DNP=4
          "-DMPIEXEC=${CINESCHED_MPIEXEC}" -DNUMPROC_FLAG=${MPIEXEC_NUMPROC_FLAG}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
set_tests_properties(executor_failure_np4 PROPERTIES
  ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi TIMEOUT 60 LABELS mpi)

# --- tasks, policies, tools ---
cinesched_mpi_test(policies_test SOURCES policies_test.cpp DEPS cinesched::policies
                   NP 1 2 3 4 8)
