# cinesched_library(name SOURCES ... DEPS ...): one library target per
# top-level folder, alias cinesched::name, includes rooted at the project so
# that code says #include "runtime/plan.hpp".
function(cinesched_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(cinesched_${name} ${ARG_SOURCES})
  add_library(cinesched::${name} ALIAS cinesched_${name})
  target_include_directories(cinesched_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/cinesched>)
  target_link_libraries(cinesched_${name} PUBLIC ${ARG_DEPS})
  set_target_properties(cinesched_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON
                        EXPORT_NAME ${name})
  install(TARGETS cinesched_${name} EXPORT cineschedTargets
          ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION include/cinesched/${name}
          FILES_MATCHING PATTERN "*.hpp")
endfunction()
