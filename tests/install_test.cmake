# Installs the build tree into a scratch prefix, moves the prefix elsewhere
# (the package must be relocatable), then configures, builds and runs a
# downstream project that uses find_package(cinesched) from the moved prefix.
#   -DBUILD= -DSOURCE= -DWORK= -DEXE=name [-DRUN="mpiexec|-n|2"] [-DARGS="a|b"]
#   (@PREFIX@ in ARGS is the moved prefix)
#   [-DEXPECT_CSV=path -DEXPECT_ROWS=n]: data.csv at path must have n rows.
#   [-DPUBLIC_HEADERS="cinesched/a.hpp|..."]: the installed include/ holds
#   exactly these files, lib/ only the shared library and the codec module,
#   the package config names no private dependency, and the build output
#   (the project compiles with -H) shows no header of one.
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/installed
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed")
endif()
set(prefix ${WORK}/moved)
file(RENAME ${WORK}/installed ${prefix})

# The private dependencies, as their headers' directories and as CMake
# package names: a host must meet none of them.
set(private_headers "/(spdlog|fmt|nlohmann|tbb|oneapi|embree3|OpenImageIO|assimp|Imath|OpenEXR)/")
set(private_packages "(TBB|embree|OpenImageIO|spdlog|fmt|nlohmann_json|assimp)")
if(PUBLIC_HEADERS)
  string(REPLACE "|" ";" expected "${PUBLIC_HEADERS}")
  list(SORT expected)
  file(GLOB_RECURSE installed RELATIVE ${prefix}/include ${prefix}/include/*)
  list(SORT installed)
  if(NOT installed STREQUAL expected)
    set(extra ${installed})
    list(REMOVE_ITEM extra ${expected})
    set(missing ${expected})
    list(REMOVE_ITEM missing ${installed})
    message(FATAL_ERROR "installed headers differ from the public set: not public but "
                        "installed: ${extra}; public but missing: ${missing}")
  endif()
  file(GLOB libs RELATIVE ${prefix}/lib ${prefix}/lib/*.a ${prefix}/lib/*.so*)
  foreach(lib IN LISTS libs)
    if(NOT lib MATCHES "^libcinesched(_codecs)?\\.so")
      message(FATAL_ERROR "installed ${prefix}/lib/${lib}: hosts link libcinesched.so only")
    endif()
  endforeach()
  file(GLOB configs ${prefix}/lib/cmake/cinesched/*.cmake)
  foreach(config IN LISTS configs)
    file(STRINGS ${config} hits REGEX "find_dependency\\(${private_packages}|${private_packages}::")
    if(hits)
      message(FATAL_ERROR "${config} names a private dependency: ${hits}")
    endif()
  endforeach()
endif()

execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} -B ${WORK}/build -G Ninja
                        -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "configuring ${SOURCE} failed:\n${out}${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK}/build RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "building ${SOURCE} failed:\n${out}${err}")
endif()
if(PUBLIC_HEADERS)
  string(REGEX MATCHALL "\n\\.+ [^\n]*${private_headers}[^\n]*" leaked "${out}${err}")
  if(leaked)
    message(FATAL_ERROR "the public headers reach private dependencies:${leaked}")
  endif()
  string(REGEX MATCHALL "\n\\.+ [^\n]*/cinesched/[^\n]*" ours "${out}${err}")
  list(LENGTH ours n)
  message(STATUS "the host's compile opened ${n} headers of cinesched")
endif()
string(REPLACE "|" ";" run "${RUN}")
string(REPLACE "@PREFIX@" "${prefix}" ARGS "${ARGS}")
string(REPLACE "|" ";" args "${ARGS}")
execute_process(COMMAND ${run} ${WORK}/build/${EXE} ${args} RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "${EXE} failed (${rc}): ${out}${err}")
endif()
message(STATUS "${out}")
set(all "${out}${err}")
include(${CMAKE_CURRENT_LIST_DIR}/expect_csv_rows.cmake)
