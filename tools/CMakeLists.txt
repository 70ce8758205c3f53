add_executable(cinesched main.cpp job_options.cpp render_command.cpp plan_command.cpp
                         speedup_table.cpp replay_command.cpp recolour_command.cpp)
# synth-trace: render costs of P-rank runs measured in one process.
target_sources(cinesched PRIVATE synth_trace_command.cpp synth_trace.cpp synth_trace_file.cpp
                                 rank_counts.cpp progress_line.cpp)
target_include_directories(cinesched PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(cinesched PRIVATE CINESCHED_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(cinesched PRIVATE cinesched::policies cinesched::tasks CLI11::CLI11)
install(TARGETS cinesched RUNTIME DESTINATION bin)
# The paper's figures (docs/paper/*.csv) built in, for the study's tables.
set(paper_dir ${PROJECT_SOURCE_DIR}/docs/paper)
foreach(pair "FIG1;paper_fig1_average_speedup" "FIG2;paper_fig2_overall_speedup_100_images"
             "FIG4;paper_fig4_render_speedup"
             "TABLE1;paper_table1_composite_over_render_isosurface_100_images"
             "TABLE2;paper_table2_scaling_40_images")
  list(GET pair 0 var)
  list(GET pair 1 stem)
  file(READ ${paper_dir}/${stem}.csv PAPER_${var})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${paper_dir}/${stem}.csv)
endforeach()
configure_file(paper_reference.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/paper_reference.cpp @ONLY)
target_sources(cinesched PRIVATE study_command.cpp study.cpp study_config.cpp study_tables.cpp
                                 policy_run.cpp ${CMAKE_CURRENT_BINARY_DIR}/paper_reference.cpp)
install(PROGRAMS study_plots.py DESTINATION share/cinesched)
