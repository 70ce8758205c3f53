cmake_minimum_required(VERSION 3.25)
project(cinesched VERSION 0.2.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CINESCHED_BUILD_TESTS "Build the GoogleTest suite" ON)
# Sanitizer builds (tools/sanitize.sh runs the suite under them):
#   -DCINESCHED_SANITIZE=address,undefined   or   -DCINESCHED_SANITIZE=thread
set(CINESCHED_SANITIZE "" CACHE STRING "address,undefined | thread | empty for none")
option(CINESCHED_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(CINESCHED_BUILD_PYTHON "Build the Python module (python/) for Debian's python3" ON)

# -fopenmp-simd honours `#pragma omp simd` without pulling in the OpenMP
# runtime: GCC 12 at -O2 leaves the pixel loops scalar otherwise.
add_compile_options(-Wall -Wextra -fopenmp-simd)
if(CINESCHED_SANITIZE)
  if(NOT CINESCHED_SANITIZE MATCHES "^(address,undefined|undefined,address|address|undefined|thread)$")
    message(FATAL_ERROR "CINESCHED_SANITIZE='${CINESCHED_SANITIZE}': allowed are "
                        "address,undefined, address, undefined or thread")
  endif()
  add_compile_options(-fsanitize=${CINESCHED_SANITIZE} -fno-omit-frame-pointer)
  # Reports need file:line: full debug information, unless the flags ask
  # for line tables only (-g1: tools/test.sh, which compiles faster so).
  string(TOUPPER "${CMAKE_BUILD_TYPE}" _build_type)
  if(NOT "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_build_type}}" MATCHES "(^| )-g1( |$)")
    add_compile_options(-g)
  endif()
  add_link_options(-fsanitize=${CINESCHED_SANITIZE})
endif()
# libFuzzer targets (tests/fuzz/, run by tools/fuzz.sh): clang only. Every
# library is built with the fuzzer's coverage and ASan+UBSan, so that the
# fuzzer sees into them and undefined behaviour ends the run as a crash.
option(CINESCHED_FUZZ "Build the libFuzzer targets in tests/fuzz (clang)" OFF)
if(CINESCHED_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CINESCHED_FUZZ needs clang (libFuzzer): CXX=clang++-14, "
                        "or run tools/fuzz.sh")
  endif()
  if(CINESCHED_SANITIZE OR NOT CINESCHED_BUILD_TESTS)
    message(FATAL_ERROR "CINESCHED_FUZZ brings its own sanitizers and needs "
                        "CINESCHED_BUILD_TESTS=ON: leave CINESCHED_SANITIZE empty")
  endif()
  # -Wno-pass-failed: under the instrumentation `#pragma omp simd` loops do
  # not vectorise, which clang reports; expected in this build.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g -Wno-pass-failed)
  add_link_options(-fsanitize=address,undefined)
endif()
# GCC 12 warns about members left out of designated initializers, which is
# how plans are written here ({.kind = ..., .rank = ...}); GCC 13 stopped.
add_compile_options(-Wno-missing-field-initializers)
# GCC 12 false positive on std::string concatenation (GCC bug 105329);
# clang has no such warning and would warn about the unknown option.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-restrict)
endif()
# We use MPI's C API only; the deprecated C++ bindings warn under -Wextra.
add_compile_definitions(OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)

include(cmake/dependencies.cmake)
include(cmake/cinesched_library.cmake)

add_subdirectory(runtime)
add_subdirectory(render)
add_subdirectory(composite)
add_subdirectory(tasks)
add_subdirectory(policies)
add_subdirectory(session)
add_subdirectory(study)

# What a host links: one shared library, libcinesched.so, made of the objects
# of every folder library (study/ too: Python reaches replay and the study). Its dependencies (oneTBB, Embree, Assimp, spdlog,
# fmt, nlohmann_json; OpenImageIO in the codec module) are private: its
# public headers (cinesched_public_headers) include none of them, so a host
# needs only MPI and the C++ standard library to compile, and the package
# asks CMake for nothing else. A static archive could not hide them: its
# users must link every dependency themselves. In the build tree it is the
# same target, for the programs that use only the public surface (docs/API.md's
# minimal program, the Python module).
cinesched_public_headers("" cinesched.hpp)
add_library(cinesched_cinesched SHARED)
add_library(cinesched::cinesched ALIAS cinesched_cinesched)
foreach(folder runtime render composite tasks policies session study)
  target_sources(cinesched_cinesched PRIVATE $<TARGET_OBJECTS:cinesched_${folder}>)
  # For their dependencies; their archives add nothing the objects lack.
  target_link_libraries(cinesched_cinesched PRIVATE cinesched_${folder})
endforeach()
target_link_libraries(cinesched_cinesched PUBLIC MPI::MPI_CXX)
target_compile_features(cinesched_cinesched INTERFACE cxx_std_20)
target_include_directories(cinesched_cinesched INTERFACE
  $<BUILD_INTERFACE:${CINESCHED_PUBLIC_INCLUDE_DIR}> $<INSTALL_INTERFACE:include>)
set_target_properties(cinesched_cinesched PROPERTIES OUTPUT_NAME cinesched EXPORT_NAME cinesched
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
add_dependencies(cinesched_cinesched cinesched_codecs)
install(TARGETS cinesched_cinesched EXPORT cineschedTargets LIBRARY DESTINATION lib)

add_subdirectory(tools)
if(CINESCHED_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# find_package(cinesched) after cmake --install: the target
# cinesched::cinesched. The package is relocatable (paths relative to its
# config file; the codec module is found beside the library).
include(CMakePackageConfigHelpers)
install(EXPORT cineschedTargets NAMESPACE cinesched:: DESTINATION lib/cmake/cinesched)
configure_package_config_file(cmake/cineschedConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cineschedConfig.cmake INSTALL_DESTINATION lib/cmake/cinesched)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cineschedConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cineschedConfig.cmake
              ${PROJECT_BINARY_DIR}/cineschedConfigVersion.cmake
        DESTINATION lib/cmake/cinesched)

if(CINESCHED_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CINESCHED_BUILD_BENCH)
  add_subdirectory(bench)
endif()
