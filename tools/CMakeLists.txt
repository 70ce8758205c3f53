add_executable(cinesched main.cpp job_options.cpp render_command.cpp plan_command.cpp
                         speedup_table.cpp replay_command.cpp)
# synth-trace: render costs of P-rank runs measured in one process.
target_sources(cinesched PRIVATE synth_trace_command.cpp synth_trace.cpp synth_trace_file.cpp
                                 rank_counts.cpp progress_line.cpp)
target_include_directories(cinesched PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(cinesched PRIVATE cinesched::policies cinesched::tasks CLI11::CLI11)
install(TARGETS cinesched RUNTIME DESTINATION bin)
