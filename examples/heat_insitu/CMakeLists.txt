# An in situ example, built as its own project against an installed cinesched:
#   cmake -S examples/heat_insitu -B build-example -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.25)
project(heat_insitu LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(cinesched REQUIRED)
add_executable(heat_insitu heat_insitu.cpp)
target_link_libraries(heat_insitu PRIVATE cinesched::cinesched)
