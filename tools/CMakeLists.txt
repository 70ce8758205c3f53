# What only the CLI's process may do (it sets the heap policy that makes a
# first touch pay off), apart so that its test links it alone.
add_library(cinesched_cli STATIC first_touch.cpp)
target_include_directories(cinesched_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(cinesched_cli PUBLIC cinesched::session)
# The `cinesched` CLI: flags, calls into the library (study/ for replay,
# synth-trace and the study), output.
add_executable(cinesched main.cpp commands.cpp job_options.cpp render_command.cpp plan_command.cpp
                         speedup_table.cpp replay_command.cpp synth_trace_command.cpp
                         study_command.cpp progress_line.cpp recolour_command.cpp policy_set.cpp)
target_include_directories(cinesched PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(cinesched PRIVATE CINESCHED_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(cinesched PRIVATE cinesched_cli cinesched::study cinesched::session
                                        CLI11::CLI11)
install(TARGETS cinesched RUNTIME DESTINATION bin)
install(PROGRAMS study_plots.py DESTINATION share/cinesched)
