# A downstream project: finds an installed cinesched and plans a job.
cmake_minimum_required(VERSION 3.25)
project(cinesched_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(cinesched REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE cinesched::cinesched)
