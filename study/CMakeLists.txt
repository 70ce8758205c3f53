# The performance study of the policies: replay of recorded costs through
# other plans, synth-trace (render costs of P-rank runs measured in one
# process), adaptive's bootstrapping, and the study's factor matrix with the
# paper's tables. The CLI (tools/) and the Python module call it.
set(paper_dir ${PROJECT_SOURCE_DIR}/docs/paper)
foreach(pair "FIG1;paper_fig1_average_speedup" "FIG2;paper_fig2_overall_speedup_100_images"
             "FIG4;paper_fig4_render_speedup"
             "TABLE1;paper_table1_composite_over_render_isosurface_100_images"
             "TABLE2;paper_table2_scaling_40_images"
             "WORKLOADS;paper_workloads_share_of_ranks")
  list(GET pair 0 var)
  list(GET pair 1 stem)
  file(READ ${paper_dir}/${stem}.csv PAPER_${var})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${paper_dir}/${stem}.csv)
endforeach()
configure_file(paper_reference.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/paper_reference.cpp @ONLY)
cinesched_library(study
  SOURCES replay.cpp synth_trace.cpp synth_trace_file.cpp rank_counts.cpp policy_run.cpp study.cpp
          study_config.cpp study_input.cpp study_tables.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/paper_reference.cpp
  DEPS cinesched::session cinesched::policies cinesched::tasks cinesched::runtime)
