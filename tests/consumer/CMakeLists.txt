# A downstream project against an installed cinesched (tests/install_test.cmake):
# a host whose own headers have the library's folder and file names
# (host/runtime/log.hpp, host/render/image.hpp, ...) on its include path,
# as a simulation's source tree often has.
cmake_minimum_required(VERSION 3.25)
project(cinesched_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(cinesched REQUIRED)
add_executable(consumer consumer.cpp)
target_include_directories(consumer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/host)
target_link_libraries(consumer PRIVATE cinesched::cinesched)
# -H: every header the compile opens, which install_test.cmake checks for
# the library's private dependencies (none may be reached).
set_source_files_properties(consumer.cpp PROPERTIES COMPILE_OPTIONS -H)
