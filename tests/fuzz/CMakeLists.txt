# Fuzz targets (docs/RELIABILITY.md, "Fuzzing"). Each <name>_fuzz.cpp defines
# LLVMFuzzerTestOneInput and has a seed corpus in corpus/<name>/.
#
# Every build makes <name>_corpus (the target with replay_main.cpp, any
# compiler) and a ctest fuzz_corpus_<name> that runs it over the committed
# corpus: what the fuzzer once found stays a regression test in CI.
# With -DCINESCHED_FUZZ=ON (clang) it also makes <name>_fuzz, the libFuzzer
# binary that tools/fuzz.sh runs.

# cinesched_fuzz_target(name SOURCES ... DEPS ...)
function(cinesched_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  set(source ${CMAKE_CURRENT_SOURCE_DIR}/${name}_fuzz.cpp)
  add_executable(${name}_corpus ${source} replay_main.cpp ${ARG_SOURCES})
  target_include_directories(${name}_corpus PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name}_corpus PRIVATE ${ARG_DEPS})
  add_test(NAME fuzz_corpus_${name}
           COMMAND ${name}_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz_corpus_${name} PROPERTIES TIMEOUT 60 LABELS fuzz)
  if(CINESCHED_FUZZ)
    add_executable(${name}_fuzz ${source} ${ARG_SOURCES})
    target_include_directories(${name}_fuzz PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name}_fuzz PRIVATE ${ARG_DEPS})
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
    set_property(GLOBAL APPEND PROPERTY CINESCHED_FUZZ_TARGETS ${name}_fuzz ${name}_corpus)
    # Under LeakSanitizer here: leave out what lsan.supp explains.
    set_tests_properties(fuzz_corpus_${name} PROPERTIES
      ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
  endif()
endfunction()

cinesched_fuzz_target(mesh DEPS cinesched::render)
cinesched_fuzz_target(measured_run DEPS cinesched::tasks nlohmann_json::nlohmann_json)
cinesched_fuzz_target(replay DEPS cinesched::policies)
cinesched_fuzz_target(database_manifest DEPS cinesched::tasks nlohmann_json::nlohmann_json)
cinesched_fuzz_target(value_parsers
  SOURCES ${PROJECT_SOURCE_DIR}/tools/job_options.cpp DEPS cinesched::study CLI11::CLI11)

if(CINESCHED_FUZZ)
  # `cmake --build build-fuzz --target fuzz_targets` builds these and only
  # what they need (tools/fuzz.sh).
  get_property(all GLOBAL PROPERTY CINESCHED_FUZZ_TARGETS)
  add_custom_target(fuzz_targets DEPENDS ${all})
endif()
