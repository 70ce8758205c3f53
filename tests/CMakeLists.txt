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

# --- composite ---

# --- runtime ---

# --- tasks, policies, tools ---
