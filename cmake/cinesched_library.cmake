# cinesched_library(name SOURCES ... [PUBLIC_HEADERS ...] DEPS ...): one
# static library target per top-level folder, alias cinesched::name. Code of
# the project says #include "runtime/plan.hpp" (includes rooted at the
# project). The folder's PUBLIC_HEADERS are the part of it a host may use:
# they alone are installed (include/cinesched/<name>/), they include each
# other as <cinesched/<name>/x.hpp>, and in the build tree that spelling
# resolves through a forwarding header in ${PROJECT_BINARY_DIR}/include, so
# that a public header including an internal one fails here as it would
# against the installed package. Hosts link the one shared library made of
# every folder (cinesched::cinesched, CMakeLists.txt); the folder libraries
# are the build's own and are not installed.
set(CINESCHED_PUBLIC_INCLUDE_DIR ${PROJECT_BINARY_DIR}/include)

# cinesched_public_headers(folder header...): installs the headers of
# `folder` and makes their build-tree forwarding headers. The list of every
# public header (relative to include/) is the global property
# CINESCHED_PUBLIC_HEADERS, which the tests compare with the installed tree.
function(cinesched_public_headers folder)
  foreach(header IN LISTS ARGN)
    set(source ${CMAKE_CURRENT_SOURCE_DIR}/${header})
    if(NOT EXISTS ${source})
      message(FATAL_ERROR "public header ${folder}/${header} does not exist")
    endif()
    if(folder STREQUAL "")
      set(relative cinesched/${header})
    else()
      set(relative cinesched/${folder}/${header})
    endif()
    file(CONFIGURE OUTPUT ${CINESCHED_PUBLIC_INCLUDE_DIR}/${relative}
         CONTENT "#pragma once\n// Build tree only: what <${relative}> names.\n#include \"${source}\"\n"
         @ONLY)
    cmake_path(GET relative PARENT_PATH destination)
    install(FILES ${source} DESTINATION include/${destination})
    set_property(GLOBAL APPEND PROPERTY CINESCHED_PUBLIC_HEADERS ${relative})
  endforeach()
endfunction()

function(cinesched_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PUBLIC_HEADERS" ${ARGN})
  add_library(cinesched_${name} STATIC ${ARG_SOURCES})
  add_library(cinesched::${name} ALIAS cinesched_${name})
  target_include_directories(cinesched_${name} PUBLIC ${PROJECT_SOURCE_DIR}
                                                      ${CINESCHED_PUBLIC_INCLUDE_DIR})
  target_link_libraries(cinesched_${name} PUBLIC ${ARG_DEPS})
  # PIC: the shared library cinesched::cinesched is made of these objects.
  set_target_properties(cinesched_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  cinesched_public_headers(${name} ${ARG_PUBLIC_HEADERS})
endfunction()
