include(${PROJECT_SOURCE_DIR}/cmake/mpi_test.cmake)
include(GoogleTest)

add_library(cinesched_mpi_test_main OBJECT mpi_test_main.cpp)
target_link_libraries(cinesched_mpi_test_main PUBLIC GTest::gtest MPI::MPI_CXX)

# cinesched_unit_test(name SOURCES ... DEPS ...): a plain GoogleTest binary.
function(cinesched_unit_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

# cinesched_mpi_test(name SOURCES ... DEPS ... NP n...): one binary, one ctest
# entry per rank count.
function(cinesched_mpi_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;NP" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} cinesched_mpi_test_main)
  foreach(np IN LISTS ARG_NP)
    add_mpi_test(${name} NP ${np} TARGET ${name})
  endforeach()
endfunction()

# --- render ---
cinesched_unit_test(render_test SOURCES render_test.cpp DEPS cinesched::render)

# --- composite ---
cinesched_mpi_test(composite_test SOURCES composite_test.cpp DEPS cinesched::composite
  NP 1 2 3 4 5 8)
cinesched_unit_test(composite_dump_test SOURCES composite_dump_test.cpp
  DEPS cinesched::tasks)
cinesched_unit_test(composite_cost_test SOURCES composite_cost_test.cpp DEPS cinesched::composite)

# --- runtime ---
cinesched_unit_test(runtime_test SOURCES runtime_test.cpp DEPS cinesched::runtime)
cinesched_unit_test(simulator_test SOURCES simulator_test.cpp DEPS cinesched::runtime)
cinesched_unit_test(first_touch_test SOURCES first_touch_test.cpp DEPS cinesched_cli)
cinesched_mpi_test(executor_test SOURCES executor_test.cpp DEPS cinesched::runtime NP 1 2 3 4)
add_executable(executor_failure executor_failure.cpp)
target_link_libraries(executor_failure PRIVATE cinesched::runtime)
# A task that throws on one rank (rank 2 of 3 or 4, rank 1 of 2) must end the whole job promptly (not
# hang: the TIMEOUT would catch that), exit non-zero and name rank and task.
string(REPLACE ";" "|" mpiexec_list "${CINESCHED_MPIEXEC}")
foreach(np 2 3 4)
  set(victim 2)
  if(np EQUAL 2)
    set(victim 1)
  endif()
  add_test(NAME executor_failure_np${np}
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:executor_failure> -DNP=${np} -DVICTIM=${victim}
            "-DMPIEXEC=${mpiexec_list}" -DNUMPROC_FLAG=${MPIEXEC_NUMPROC_FLAG}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_failure.cmake)
  set_tests_properties(executor_failure_np${np} PROPERTIES
    ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi TIMEOUT 60 LABELS mpi)
endforeach()

# Sanitizer builds: a leak and a race of ours, through the Executor under
# MPI, must be reported whatever tools/sanitizers/ suppresses (see there).
if(CINESCHED_SANITIZE)
  add_executable(sanitizer_canary sanitizer_canary.cpp)
  target_link_libraries(sanitizer_canary PRIVATE cinesched::runtime)
  set(canary_modes "")
  if(CINESCHED_SANITIZE MATCHES "address")
    list(APPEND canary_modes "leak|LeakSanitizer: detected memory leaks[^@]*canary_leak")
  endif()
  if(CINESCHED_SANITIZE MATCHES "thread")
    list(APPEND canary_modes "race|ThreadSanitizer: data race[^@]*canary_race")
  endif()
  foreach(m IN LISTS canary_modes)
    string(REPLACE "|" ";" parts "${m}")
    list(GET parts 0 mode)
    list(GET parts 1 expect)
    add_mpi_test(sanitizer_canary_${mode} NP 2 TARGET sanitizer_canary ARGS ${mode} TIMEOUT 120)
    set_tests_properties(sanitizer_canary_${mode}_np2 PROPERTIES PASS_REGULAR_EXPRESSION "${expect}")
  endforeach()
endif()

# --- tasks, policies, tools ---
cinesched_unit_test(database_directory_test SOURCES database_directory_test.cpp
  DEPS cinesched::tasks)
cinesched_unit_test(measured_run_test SOURCES measured_run_test.cpp DEPS cinesched::tasks)
cinesched_unit_test(image_files_test SOURCES image_files_test.cpp
  DEPS cinesched::tasks OpenImageIO::OpenImageIO)
target_compile_definitions(image_files_test PRIVATE CINESCHED_PNGCHECK="${CINESCHED_PNGCHECK}")
# cli_test(name RC rc REGEX re... [NP n] [FRESH dir] [CREATES file...] ARGS
# args...): one command line of the cinesched executable, optionally under
# mpiexec, with its expected exit code and output; bad input must leave no
# output directory behind. FRESH is removed before the command runs, and each
# of CREATES must exist afterwards.
function(cli_test name)
  cmake_parse_arguments(ARG "" "RC;NP;FRESH" "REGEX;ARGS;MPIEXEC_FLAGS;CREATES" ${ARGN})
  set(out ${CMAKE_CURRENT_BINARY_DIR}/cli_${name}.out)
  set(cmd $<TARGET_FILE:cinesched>)
  if(ARG_NP)
    set(cmd ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${ARG_NP} ${ARG_MPIEXEC_FLAGS} ${cmd})
  endif()
  # Lists travel to the script joined by "|", which no argument here contains.
  string(REPLACE ";" "|" cmd_list "${cmd};${ARG_ARGS}")
  string(REPLACE "@OUT@" "${out}" cmd_list "${cmd_list}")
  string(REPLACE ";" "|" regex_list "${ARG_REGEX}")
  string(REPLACE ";" "|" creates_list "${ARG_CREATES}")
  # A failing command's own --out (not @OUT@) must be left as it was.
  set(keep "")
  list(FIND ARG_ARGS "--out" at)
  if(NOT ARG_RC EQUAL 0 AND at GREATER -1)
    math(EXPR at "${at} + 1")
    list(GET ARG_ARGS ${at} given)
    if(NOT given STREQUAL "@OUT@")
      set(keep "-DKEEP_PATH=${given}")
    endif()
  endif()
  add_test(NAME cli_${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${cmd_list}" -DEXPECT_RC=${ARG_RC}
            "-DEXPECT_REGEX=${regex_list}" -DNO_PATH=${out} ${keep}
            "-DFRESH=${ARG_FRESH}" "-DCREATES=${creates_list}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.cmake)
  set_tests_properties(cli_${name} PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                       RESOURCE_LOCK mpi TIMEOUT 120)
endfunction()

cli_test(images_zero RC 2 REGEX "--images" "1 to 100000" ARGS render --images 0 --out @OUT@)
cli_test(images_zero_np2 RC 2 NP 2 REGEX "--images" ARGS render --images 0 --out @OUT@)
cli_test(policy_unknown RC 2 REGEX "--policy" "traditional, render-then-composite" "or all"
         ARGS render --policy nope --out @OUT@)
cli_test(resolution_zero RC 2 REGEX "--resolution" "WxH" ARGS render --resolution 0x5 --out @OUT@)
cli_test(workload_unknown RC 2 REGEX "--workload" "balanced, imbalanced, slice"
         ARGS render --workload cube --out @OUT@)
cli_test(camera_unknown RC 2 REGEX "--camera" "inverse-cinema" ARGS render --camera fisheye --out @OUT@)
cli_test(compositor_unknown RC 2 REGEX "--compositor" "binary-swap"
         ARGS render --compositor tree --out @OUT@)
cli_test(type_unknown RC 2 REGEX "--type" "static" ARGS render --type hdr --out @OUT@)
cli_test(budget_too_small RC 2 NP 2 REGEX "--budget: .*budget of 1.0 KiB \\(1024 bytes\\)" "524288 bytes"
         ARGS render --budget 1KiB --out @OUT@)
cli_test(out_not_a_directory RC 2 NP 2 REGEX "--out: '/etc/hostname' exists and is not a directory"
         ARGS render --images 1 --out /etc/hostname)
# A directory of something else is never replaced by a database: a scratch
# folder made here (a regression must not cost the tests' own sources).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/cli_foreign_directory/run.json "{\"mine\": 1}\n")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/cli_foreign_directory/notes.txt "keep\n")
cli_test(out_foreign_directory RC 2 NP 2
         REGEX "--out: .*cli_foreign_directory' is not a database this program wrote"
         ARGS render --images 1 --out ${CMAKE_CURRENT_BINARY_DIR}/cli_foreign_directory)
cli_test(cells_below_block_grid RC 2 NP 3 REGEX "--cells: 2 is fewer than the 3 blocks"
         "allowed for 3 ranks: 3\\.\\.4096" ARGS render --cells 2 --out @OUT@)
# plan checks the cells the same way, for the ranks it plans for.
cli_test(plan_cells_below_block_grid RC 2 REGEX "--cells: 1 is fewer than the 3 blocks"
         "allowed for 3 ranks: 3\\.\\.4096" ARGS plan --cells 1 --ranks 3)
# 4097^3 field samples (1.1 TB) were a bare std::bad_alloc; on any machine
# now a refusal up front with the most cells that fit.
cli_test(cells_beyond_memory RC 2 NP 2
         REGEX "--cells: 4096 cells make the isosurface workload's largest block \\(rank . of 2\\)"
         "more than the .* of memory per rank here" "allowed here: --cells 2\\.\\.[0-9]+"
         ARGS render --workload isosurface --cells 4096 --out @OUT@)
cli_test(budget_negative RC 2 REGEX "--budget: '-5MiB' is negative"
         ARGS render --budget=-5MiB --out @OUT@)
# A failure while running (the trace cannot be written: /dev/full) exits 3
# on every rank, and the staging directory goes with it.
cli_test(run_failed_removes_staging RC 3 NP 2
         REGEX "cinesched render: the run failed: rank 0, task 'writing the trace': cannot write trace file '/dev/full'"
         ARGS render --images 2 --resolution 32x32 --cells 8 --trace /dev/full --out @OUT@)
cli_test(trace_unwritable RC 2 REGEX "--trace: ./etc/hostname. is not a directory"
         ARGS render --images 1 --trace /etc/hostname/trace.json --out @OUT@)
# A --trace in a directory that does not exist yet gets it, as --out and
# --dump-subimages do (the check accepted it: it could be made).
set(trace_dir ${CMAKE_CURRENT_BINARY_DIR}/cli_trace_new_dir)
cli_test(trace_new_directory RC 0 REGEX "Cinema database: " FRESH ${trace_dir}
         CREATES ${trace_dir}/a/b/t.json
         ARGS render --images 2 --resolution 32x32 --cells 8 --trace ${trace_dir}/a/b/t.json
              --out ${trace_dir}/db.cdb)
set(trace_dir ${CMAKE_CURRENT_BINARY_DIR}/cli_trace_new_dir_all)
cli_test(trace_new_directory_all_np2 RC 0 NP 2 REGEX "speed-up" FRESH ${trace_dir}
         CREATES ${trace_dir}/a/t.json.traditional.json ${trace_dir}/a/t.json.adaptive.json
         ARGS render --policy all --images 2 --resolution 32x32 --cells 8
              --trace ${trace_dir}/a/t.json --out ${trace_dir}/all)
# Bad mesh files (written by the fixture's script) are bad input: refused
# on every rank before any output exists, exit 2, naming --workload and the
# file. Each of these crashed, hung, was cut short silently or ended in
# MPI_Abort with a staging directory left.
set(mesh_dir ${CMAKE_CURRENT_BINARY_DIR}/mesh_files)
add_test(NAME mesh_files_made
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_mesh_files.sh ${mesh_dir})
set_tests_properties(mesh_files_made PROPERTIES FIXTURES_SETUP mesh_files)
foreach(t IN ITEMS
    "nan|2|nan.ply|vertex 1 of 3: coordinate x is not finite"
    "nan_binary|1|nan_binary.ply|vertex 1 of 3: coordinate x is not finite"
    "index_ply|2|index.ply|face 0 of 1: vertex index 7 is outside 0..2"
    "index_obj|1|index.obj|vertex index out of range"
    "claims_faces|1|claims_faces.ply|declares 5 face elements but the file ends after 1"
    "claims_binary|2|claims_binary.ply|declares 200000000 face elements"
    "truncated|2|truncated.ply|the file is truncated: it ends at byte [0-9]+, inside face 1 of 2"
    "no_faces|1|no_faces.ply|it holds no triangles"
    "lines|1|lines.obj|it holds no triangles"
    "missing|2|missing.ply|cannot read it: No such file or directory"
    "directory|1|a_directory.ply|cannot read it: it is a directory")
  string(REPLACE "|" ";" parts "${t}")
  list(GET parts 0 name)
  list(GET parts 1 np)
  list(GET parts 2 file)
  list(GET parts 3 why)
  cli_test(mesh_${name} RC 2 NP ${np}
           REGEX "cinesched render: --workload: .*mesh file '${mesh_dir}/${file}': .*${why}"
           ARGS render --workload mesh:${mesh_dir}/${file} --images 2 --resolution 32x32
                --cells 8 --out @OUT@)
  set_tests_properties(cli_mesh_${name} PROPERTIES FIXTURES_REQUIRED mesh_files)
endforeach()
# The fixture's good file renders: the bad ones fail for what is wrong with them.
cli_test(mesh_good RC 0 NP 2 REGEX "Cinema database: "
         ARGS render --workload mesh:${mesh_dir}/good.ply --images 2 --resolution 32x32 --cells 8
              --out ${CMAKE_CURRENT_BINARY_DIR}/cli_mesh_good.cdb)
# --colour-by names a vertex property the file must have; only mesh files have them.
cli_test(mesh_colour_by_missing RC 2 NP 2
         REGEX "mesh file '${mesh_dir}/good.ply': its vertices have no property 'heat'"
         ARGS render --workload mesh:${mesh_dir}/good.ply --colour-by heat --images 2
              --resolution 32x32 --cells 8 --out @OUT@)
set_tests_properties(cli_mesh_colour_by_missing PROPERTIES FIXTURES_REQUIRED mesh_files)
cli_test(colour_by_not_a_mesh RC 2 REGEX "--colour-by: only a mesh:PATH workload"
         ARGS render --workload isosurface --colour-by heat --out @OUT@)
cli_test(colour_map_unknown RC 2 REGEX "--colour-map" "viridis, inferno, cividis, cool-warm"
         ARGS render --colour-map jet --out @OUT@)
cli_test(scalar_range_bad RC 2 REGEX "--scalar-range" "LO < HI"
         ARGS render --scalar-range 1,1 --out @OUT@)
cli_test(synth_mesh_truncated RC 2
         REGEX "cinesched synth-trace: --workload: mesh file '${mesh_dir}/truncated.ply'"
         ARGS synth-trace --workload mesh:${mesh_dir}/truncated.ply --ranks 8 --cells 8 --out @OUT@)
set_tests_properties(cli_mesh_good cli_synth_mesh_truncated PROPERTIES
                     FIXTURES_REQUIRED mesh_files)
# --costs: negative, non-finite and duplicate entries, and a small file that
# claims 4000 ranks of 100000 images, refused with their position (exit 2).
set(costs_head "{\"policy\": \"traditional\", \"images\": 2, \"image_type\": \"static\", \"width\": 32, \"height\": 32, \"workload\": \"imbalanced\", \"camera\": \"cinema\", \"cells\": 8")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/costs_negative.json
     "${costs_head}, \"ranks\": 1, \"per_rank\": [{\"rank\": 0, \"render_costs\": [0.1, -0.5], \"active_pixels\": [1, 2]}]}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/costs_nan.json
     "${costs_head}, \"ranks\": 1, \"per_rank\": [{\"rank\": 0, \"render_costs\": [0.1, NaN], \"active_pixels\": [1, 2]}]}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/costs_duplicate.json
     "${costs_head}, \"ranks\": 2, \"per_rank\": [{\"rank\": 0, \"render_costs\": [0.1, 0.2], \"active_pixels\": [1, 2]}, {\"rank\": 0, \"render_costs\": [0.1, 0.2], \"active_pixels\": [1, 2]}]}")
string(REPEAT "{}, " 3999 many_entries)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/costs_claims.json
     "${costs_head}, \"ranks\": 4000, \"per_rank\": [${many_entries}{}]}")
foreach(t IN ITEMS
    "negative|costs_negative.json: per_rank\\[0\\]\\.render_costs\\[1\\]: -0\\.5 is negative or not finite"
    "nan|costs_nan.json: byte [0-9]+: not valid JSON"
    "duplicate|costs_duplicate.json: per_rank\\[1\\]\\.rank: rank 0 appears twice"
    "claims|costs_claims.json: per_rank\\[0\\]: missing 'render_costs'")
  string(REPLACE "|" ";" parts "${t}")
  list(GET parts 0 name)
  list(GET parts 1 why)
  cli_test(costs_${name} RC 2 REGEX "cinesched render: --costs: .*${why}"
           ARGS render --policy adaptive --costs ${CMAKE_CURRENT_BINARY_DIR}/costs_${name}.json
                --images 2 --resolution 32x32 --cells 8 --out @OUT@)
endforeach()
# Impossible requests are refused before any work, with exit 2, naming the
# field and the limit (docs/RELIABILITY.md, "Sized before any work"): a
# device read as a file, a 1e308 cost, a key given twice, a plan beyond
# 2^24 renders or beyond the node's memory (16384 x 1000 adaptive: about
# 72 GB to build and print), images beyond a rank's memory (64 of 16384^2
# held at once under render-then-composite: 128 GiB per rank).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/costs_absurd.json
     "${costs_head}, \"ranks\": 1, \"per_rank\": [{\"rank\": 0, \"render_costs\": [0.1, 1e308], \"active_pixels\": [1, 2]}]}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/costs_key_twice.json
     "${costs_head}, \"cells\": 16, \"ranks\": 1, \"per_rank\": [{\"rank\": 0, \"render_costs\": [0.1, 0.2], \"active_pixels\": [1, 2]}]}")
cli_test(costs_absurd RC 2
         REGEX "--costs: .*costs_absurd.json: per_rank\\[0\\]\\.render_costs\\[1\\]: 1e\\+308 s is more than the 1e\\+06 s"
         ARGS render --policy adaptive --costs ${CMAKE_CURRENT_BINARY_DIR}/costs_absurd.json
              --images 2 --resolution 32x32 --cells 8 --out @OUT@)
cli_test(costs_key_twice RC 2 REGEX "--costs: .*costs_key_twice.json: the top level: the key 'cells' is given twice"
         ARGS render --policy adaptive --costs ${CMAKE_CURRENT_BINARY_DIR}/costs_key_twice.json
              --images 2 --resolution 32x32 --cells 8 --out @OUT@)
cli_test(costs_device RC 2 REGEX "--costs: '/dev/zero' is a device, not a file"
         ARGS render --policy adaptive --costs /dev/zero --images 2 --cells 8 --out @OUT@)
cli_test(replay_device RC 2 REGEX "cinesched replay: '/dev/zero' is a device, not a file"
         ARGS replay /dev/zero)
cli_test(plan_beyond_limit RC 2
         REGEX "cinesched plan: --ranks, --images: 65536 ranks x 100000 images make a plan of 6553600000 render tasks, more than the 16777216 a plan may hold"
         ARGS plan --ranks 65536 --images 100000)
cli_test(plan_beyond_memory RC 2
         REGEX "cinesched plan: --ranks, --images: 16384 ranks x 1000 images make a plan of 16384000 render tasks, which takes about .* to build and print under adaptive, more than the .* a plan may take of the .* of memory per rank here"
         ARGS plan --policy adaptive --ranks 16384 --images 1000)
cli_test(plan_mesh_missing RC 2
         REGEX "cinesched plan: --workload: mesh file '/nonexistent/m.ply': cannot read it"
         ARGS plan --workload mesh:/nonexistent/m.ply)
cli_test(render_images_beyond_memory_np2 RC 2 NP 2
         REGEX "cinesched render: --resolution: 16384x16384 static images: the plan holds .* at once on rank [01] .*more than the .* its images may take of the .* of memory per rank here"
         ARGS render --policy render-then-composite --images 64 --resolution 16384x16384
              --cells 8 --out @OUT@)
# A user's speedup.csv with --trace on 2 ranks: rank 0 alone found the
# problem and the ranks' checks went out of step (a hang); refused instead.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/cli_users_suite/speedup.csv "mine\n")
cli_test(speedup_not_ours_np2 RC 2 NP 2
         REGEX "--out: '.*cli_users_suite' is not a database this program wrote"
         ARGS render --policy all --images 2 --cells 8
              --trace ${CMAKE_CURRENT_BINARY_DIR}/cli_users_suite_trace.json
              --out ${CMAKE_CURRENT_BINARY_DIR}/cli_users_suite)
# A trailing slash names the database directory itself.
cli_test(out_trailing_slash RC 0 NP 2 REGEX "Cinema database: .*cli_slash.cdb  "
         ARGS render --images 2 --resolution 32x32 --cells 8
              --out ${CMAKE_CURRENT_BINARY_DIR}/cli_slash.cdb/)
# Open MPI's default binding, a core per rank: the tasks run on the calling
# thread, and run.json says so in a form replay reads.
cli_test(render_bound_to_a_core RC 0 NP 2 MPIEXEC_FLAGS --bind-to core
         REGEX "1 threads per rank: the calling thread" "Cinema database: "
         ARGS render --images 2 --resolution 32x32 --cells 8
              --out ${CMAKE_CURRENT_BINARY_DIR}/cli_bound.cdb)
# docs/CLUSTER.md's recipes: the Slurm script parses; its srun options run
# through mpiexec here.
add_test(NAME cluster_recipes
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_recipes.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/cluster_recipes ${CINESCHED_MPIEXEC})
set_tests_properties(cluster_recipes PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 120)
# More ranks than the node has cores: one clear warning (where the machine
# running the suite has fewer than 4 cores, as CI's 2).
cmake_host_system_information(RESULT suite_cores QUERY NUMBER_OF_LOGICAL_CORES)
if(suite_cores LESS 4)
  cli_test(render_oversubscribed_warns RC 0 NP 4
           REGEX "4 ranks share this node's ${suite_cores} cores: waiting ranks spin"
           ARGS render --images 2 --resolution 32x32 --cells 8
                --out ${CMAKE_CURRENT_BINARY_DIR}/cli_oversubscribed.cdb)
endif()
cli_test(plan_json RC 0 REGEX "\"kind\": \"composite\"" "\"placement\": \"collective\""
         ARGS plan --policy traditional --images 3 --ranks 4 --format json)
cli_test(plan_dot RC 0 REGEX "digraph plan" "R\\(3,2\\)" "C\\(2\\)"
         ARGS plan --policy traditional --images 3 --ranks 4 --format dot)
cli_test(plan_bad_format RC 2 REGEX "--format" ARGS plan --format yaml)
cli_test(render_help RC 0 REGEX "--workload" "--budget" ARGS render --help)
# The main path end to end on 3 ranks: database and run.json appear.
cli_test(render_np3 RC 0 NP 3 REGEX "Cinema database: "
         ARGS render --workload balanced --images 4 --resolution 64x48 --cells 12
              --policy no-gather --out ${CMAKE_CURRENT_BINARY_DIR}/cli_render_np3.cdb)
# A single run's table: one-time costs apart, adaptive choosing from this run.
cli_test(render_all_table RC 0 NP 2 REGEX "setup s: one-time" "steady state from the first image"
         "adaptive: [a-z-]+ +" ARGS render --images 4 --resolution 32x32 --cells 8 --policy all
         --out ${CMAKE_CURRENT_BINARY_DIR}/cli_all)
# No data loss on the output path: users' folders, kills at any moment, two
# runs on one --out, files inside --out (works in its own scratch directory).
add_test(NAME output_safety
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/output_safety.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/output_safety)
set_tests_properties(output_safety PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 300)
# A full disk before and during a run, one policy and --policy all, on a
# small tmpfs (root only; skipped elsewhere).
add_test(NAME disk_full
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/disk_full.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/disk_full ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG})
set_tests_properties(disk_full PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 400 LABELS mpi SKIP_RETURN_CODE 77)
# --resume after kill -9: the images a killed run wrote are kept, and the
# database sealed is an uninterrupted run's, file for file.
add_test(NAME resume_after_kill
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/resume_after_kill.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/resume_after_kill ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG})
set_tests_properties(resume_after_kill PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)
# Output the ranks do not share is refused (exit 2); a hostfile launch works.
add_test(NAME shared_output
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/shared_output.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/shared_output ${CINESCHED_MPIEXEC})
set_tests_properties(shared_output PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 120 LABELS mpi)
# --composite-transport: the in-place path on one node against the message path.
foreach(np 1 2 3 4)
  add_test(NAME composite_transport_np${np}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/composite_transport.sh $<TARGET_FILE:cinesched>
            ${CMAKE_CURRENT_BINARY_DIR}/composite_transport_np${np} ${np} ${CINESCHED_MPIEXEC})
  set_tests_properties(composite_transport_np${np} PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                       RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)
endforeach()
# A Session host killed within a step, then restarted from its checkpoint.
if(CINESCHED_BUILD_BENCH)
  add_test(NAME sink_killed_step
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sink_killed_step.sh $<TARGET_FILE:sink_bench>
            ${CMAKE_CURRENT_BINARY_DIR}/sink_killed_step ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG})
  set_tests_properties(sink_killed_step PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                       RESOURCE_LOCK mpi TIMEOUT 120 LABELS mpi)
endif()
# replay: one small trace recorded, then replayed every way; bad input exits 2.
set(replay_trace ${CMAKE_CURRENT_BINARY_DIR}/replay_trace.json)
cli_test(replay_record RC 0 NP 2 REGEX "Cinema database: "
         ARGS render --images 4 --resolution 32x32 --cells 8 --policy traditional
              --trace ${replay_trace} --out ${CMAKE_CURRENT_BINARY_DIR}/replay_recorded.cdb)
set_tests_properties(cli_replay_record PROPERTIES FIXTURES_SETUP replay_trace)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/replay_truncated.json "{\"traceEvents\": [{\"ph\": ")
foreach(t IN ITEMS
    "table|0|replaying trace.*fitted to 4 measured (in-place )?collectives .latency per round.*scanning|no-gather +A4 +4|speed-up|replay|${replay_trace}|--policy|all"
    "json|0|\"total_seconds\"|\"speedup_over_traditional\"|\"batch_size\": 4|replay|${replay_trace}|--policy|no-gather|--json"
    "runjson|0|replaying run.json|replay|${CMAKE_CURRENT_BINARY_DIR}/replay_recorded.cdb/run.json"
    "budget|0|no-gather +A4 +[12] |replay|${replay_trace}|--budget|48KiB"
    "wrong_ranks|2|recorded on 2 ranks, not 8|replay|${replay_trace}|--ranks|8"
    "bad_network|2|--network: unknown network 'infiniband'; allowed: shared-memory, gemini|replay|${replay_trace}|--network|infiniband"
    "truncated|2|replay_truncated.json: byte [0-9]+: not valid JSON|replay|${CMAKE_CURRENT_BINARY_DIR}/replay_truncated.json"
    "small_budget|2|--budget: the memory budget|replay|${replay_trace}|--budget|1KiB"
    "profile|0|replaying trace|replay|${replay_trace}|--render-profile|${CMAKE_CURRENT_BINARY_DIR}/replay_profile.csv")
  string(REPLACE "|" ";" parts "${t}")
  list(POP_FRONT parts name rc)
  set(regex "")
  set(args "")
  set(in_args FALSE)
  foreach(part IN LISTS parts)
    if(part STREQUAL "replay")
      set(in_args TRUE)
    endif()
    if(in_args)
      list(APPEND args "${part}")
    else()
      list(APPEND regex "${part}")
    endif()
  endforeach()
  cli_test(replay_${name} RC ${rc} REGEX ${regex} ARGS ${args})
  set_tests_properties(cli_replay_${name} PROPERTIES FIXTURES_REQUIRED replay_trace)
endforeach()
# replay's self-check against the recorded run, and what it assumes.
add_test(NAME replay_check
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/replay_check_test.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/replay_check ${CMAKE_CURRENT_BINARY_DIR}/replay_recorded.cdb/run.json)
set_tests_properties(replay_check PROPERTIES FIXTURES_REQUIRED replay_trace TIMEOUT 60)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/replay_network_typo.json
     "{\"latency_seconds\": 1e-6, \"message_seconds\": 1e-6, \"bandwidth_bytes_per_second\": 1e9,
       \"composite_bytes_per_second\": 1e9, \"scan_pixel_per_second\": 1e9}\n")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/replay_network_partial.json
     "{\"latency_seconds\": 1e-6, \"message_seconds\": 1e-6, \"bandwidth_bytes_per_second\": 1e9,
       \"composite_bytes_per_second\": 1e9, \"scan_pixels_per_second\": 1e9}\n")
foreach(t IN ITEMS
    "compositor|0|assumes: 2 ranks, [0-9]+ threads? per rank[^,]*, budget unlimited, compositor radix-k|network shared-memory: latency .* us per round, .* us per message, bandwidth .* GB/s per rank .*compositing .* GB/s, scanning|replay|${replay_trace}|--compositor|radix-k"
    "bad_compositor|2|--compositor: .*direct-send|replay|${replay_trace}|--compositor|tree"
    "network_unknown_key|2|--network: '.*replay_network_typo.json': unknown key 'scan_pixel_per_second' \\(allowed: name, latency_seconds|replay|${replay_trace}|--network|${CMAKE_CURRENT_BINARY_DIR}/replay_network_typo.json"
    "network_missing_rate|2|--network: '.*replay_network_partial.json': missing 'node_bandwidth_bytes_per_second'|replay|${replay_trace}|--network|${CMAKE_CURRENT_BINARY_DIR}/replay_network_partial.json"
    "trace_out_unwritable|2|--trace-out: '/etc/hostname' is not a directory|replay|${replay_trace}|--policy|traditional|--trace-out|/etc/hostname/x.json"
    "help_network_keys|0|latency_seconds, message_seconds, bandwidth_bytes_per_second, composite_bytes_per_second, scan_pixels_per_second, node_bandwidth_bytes_per_second|--compositor|replay|--help")
  string(REPLACE "|" ";" parts "${t}")
  list(POP_FRONT parts name rc)
  list(FIND parts "replay" at)
  list(SUBLIST parts 0 ${at} regex)
  list(SUBLIST parts ${at} -1 args)
  cli_test(replay_${name} RC ${rc} REGEX ${regex} ARGS ${args})
  set_tests_properties(cli_replay_${name} PROPERTIES FIXTURES_REQUIRED replay_trace)
endforeach()
cinesched_unit_test(policies_unit_test SOURCES policies_unit_test.cpp DEPS cinesched::policies)
cinesched_mpi_test(policies_test SOURCES policies_test.cpp DEPS cinesched::session
                   NP 1 2 3 4 8)
cinesched_mpi_test(session_test SOURCES session_test.cpp DEPS cinesched::session
                   NP 1 2 3 4 8)
# What a host that catches cinesched::Error alone gets for each class of failure.
cinesched_mpi_test(error_boundary_test SOURCES error_boundary_test.cpp DEPS cinesched::session
                   NP 1 2)
cinesched_mpi_test(view_figures_test SOURCES view_figures_test.cpp DEPS cinesched::session
                   NP 1 3)
# A host writing only PNG maps neither OpenImageIO nor its threads.
cinesched_mpi_test(png_host_test SOURCES png_host_test.cpp DEPS cinesched::session NP 1 2)
# The Session at every MPI thread level, unbound and bound as Open MPI binds
# by default (a core per rank: no oneTBB worker, tasks on the calling
# thread): images equal to a single-rank render, every MPI call within the
# level's rule (checked through the MPI profiling interface).
add_executable(thread_level_test thread_level_test.cpp)
target_link_libraries(thread_level_test PRIVATE cinesched::session GTest::gtest MPI::MPI_CXX)
foreach(level single funneled serialized multiple)
  foreach(np 2 3)
    add_mpi_test(thread_level_${level} NP ${np} TARGET thread_level_test ARGS ${level})
  endforeach()
endforeach()
add_mpi_test(thread_level_funneled_bound NP 2 TARGET thread_level_test ARGS funneled bound
             MPIEXEC_FLAGS --bind-to core)
add_mpi_test(thread_level_multiple_bound NP 3 TARGET thread_level_test ARGS multiple bound
             MPIEXEC_FLAGS --bind-to core:overload-allowed)
# A failure at every task of every policy's plan, with every compositor:
# the same Error on every rank, never a hang (the TIMEOUT).
cinesched_mpi_test(failure_injection_test SOURCES failure_injection_test.cpp
                   DEPS cinesched::policies NP 2 3)
cinesched_mpi_test(cinema_sink_test SOURCES cinema_sink_test.cpp DEPS cinesched::session
                   NP 1 2 3)

# --- synth-trace: render costs of P-rank runs measured in one process ---
cinesched_unit_test(synth_trace_test SOURCES synth_trace_test.cpp DEPS cinesched::study)
cli_test(synth_ranks_no_cube RC 2 REGEX "--ranks: range '130..200' contains no perfect cube"
         "A..B" ARGS synth-trace --ranks 130..200 --out @OUT@)
cli_test(synth_ranks_malformed RC 2 REGEX "--ranks: 'x' in '8,x' is not a rank count"
         ARGS synth-trace --ranks 8,x --out @OUT@)
cli_test(synth_ranks_twice RC 2 REGEX "--ranks: rank count 8 is listed twice"
         ARGS synth-trace --ranks 8,1..8 --out @OUT@)
cli_test(synth_cells_below_block_grid RC 2 REGEX "--cells: 12 is fewer than the 16 blocks"
         "of 4096 ranks"
         ARGS synth-trace --ranks 8,4096 --cells 12 --out @OUT@)
cli_test(synth_out_not_ours RC 2
         REGEX "--out: '/etc/hostname' exists and is not a synth-trace file written by cinesched"
         ARGS synth-trace --ranks 8 --out /etc/hostname)
cli_test(synth_out_missing_dir RC 2 REGEX "--out: directory '.*/no-such-dir' does not exist"
         ARGS synth-trace --ranks 8 --out ${CMAKE_CURRENT_BINARY_DIR}/no-such-dir/t.json)
cli_test(synth_out_required RC 2 REGEX "--out is required" ARGS synth-trace --ranks 8)
cli_test(synth_measure_larger RC 2 REGEX "--measure-resolution: 128x128 is larger"
         ARGS synth-trace --resolution 64x64 --measure-resolution 128x128 --out @OUT@)
cli_test(synth_measure_aspect RC 2 REGEX "--measure-resolution: 32x16 does not have the aspect"
         ARGS synth-trace --resolution 64x64 --measure-resolution 32x16 --out @OUT@)
cli_test(synth_measure_malformed RC 2 REGEX "--measure-resolution" "WxH"
         ARGS synth-trace --measure-resolution 32 --out @OUT@)
cli_test(synth_ray_sample_bad RC 2 REGEX "--ray-sample: 3 not in .1,2,4,8,16."
         ARGS synth-trace --ray-sample 3 --out @OUT@)
cli_test(synth_under_mpiexec RC 2 NP 2 REGEX "run it without mpiexec"
         ARGS synth-trace --ranks 8 --out @OUT@)
cli_test(synth_help RC 0 REGEX "--ranks" "perfect cube" "Scaling rule: .*\\(W\\*H\\)/\\(w\\*h\\)"
         "cost 0" ARGS synth-trace --help)
# A tiny real run (3^3 has an empty centre block), then its file against the schema.
set(synth_tiny ${CMAKE_CURRENT_BINARY_DIR}/synth_tiny.json)
cli_test(synth_tiny RC 0 REGEX "sum-of-max" "scaling check \\(" "wrote .*synth_tiny.json"
         "compositor binary-swap \\(recorded for replay"
         ARGS synth-trace --ranks 8,27 --images 3 --resolution 64x64 --measure-resolution 32x32
              --cells 24 --compositor binary-swap --out ${synth_tiny})
set_tests_properties(cli_synth_tiny PROPERTIES FIXTURES_SETUP synth_tiny)
# replay assumes the compositor synth-trace recorded, unless told another.
cli_test(replay_synth_compositor RC 0 REGEX "compositor binary-swap"
         ARGS replay ${synth_tiny} --ranks 8 --policy no-gather)
cli_test(replay_synth_compositor_told RC 0 REGEX "compositor radix-k"
         ARGS replay ${synth_tiny} --ranks 8 --policy no-gather --compositor radix-k)
set_tests_properties(cli_replay_synth_compositor cli_replay_synth_compositor_told
                     PROPERTIES FIXTURES_REQUIRED synth_tiny)
add_executable(synth_trace_check synth_trace_check.cpp)
target_link_libraries(synth_trace_check PRIVATE nlohmann_json::nlohmann_json)
add_test(NAME synth_trace_schema
         COMMAND synth_trace_check ${synth_tiny} 3 8 27 --expect-empty)
set_tests_properties(synth_trace_schema PROPERTIES FIXTURES_REQUIRED synth_tiny TIMEOUT 60)

# The in situ example, as its own project against the installed library, on
# 2 ranks: 21 steps rendered every 10 (3 steps) of 4 views into one database.
set(heat_work ${CMAKE_CURRENT_BINARY_DIR}/heat_insitu)
add_test(NAME example_heat_insitu
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
          -DSOURCE=${PROJECT_SOURCE_DIR}/examples/heat_insitu -DWORK=${heat_work}
          -DEXE=heat_insitu "-DRUN=${mpiexec_list}|${MPIEXEC_NUMPROC_FLAG}|2"
          "-DARGS=${heat_work}/out.cdb|20|10|4|64"
          -DEXPECT_CSV=${heat_work}/out.cdb/data.csv -DEXPECT_ROWS=12
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(example_heat_insitu PROPERTIES
  ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)

# docs/API.md's minimal program, extracted from the page, compiled against
# the umbrella target and run on 2 ranks: the documentation cannot drift.
set(api_doc ${PROJECT_SOURCE_DIR}/docs/API.md)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${api_doc})
file(READ ${api_doc} api_text)
# docs_code_block(lang out): the first ```lang block of docs/API.md.
function(docs_code_block lang out)
  string(FIND "${api_text}" "```${lang}\n" begin)
  if(begin LESS 0)
    message(FATAL_ERROR "docs/API.md has no ```${lang} block")
  endif()
  string(LENGTH "```${lang}\n" fence)
  math(EXPR begin "${begin} + ${fence}")
  string(SUBSTRING "${api_text}" ${begin} -1 rest)
  string(FIND "${rest}" "\n```" length)
  string(SUBSTRING "${rest}" 0 ${length} code)
  set(${out} "${code}" PARENT_SCOPE)
endfunction()
docs_code_block(cpp api_code)

# find_package(cinesched) works for a downstream project after cmake --install
# and a move of the prefix: a host with headers of the library's names on its
# include path renders on 2 ranks, loading the library and its codec module
# from the moved prefix; the prefix holds only the public headers, and the
# host meets none of the library's private dependencies.
# The public set is docs/API.md's list (its first ```text block).
docs_code_block(text public_headers)
string(STRIP "${public_headers}" public_headers)
string(REPLACE "\n" "|" public_headers "${public_headers}")
set(consumer_work ${CMAKE_CURRENT_BINARY_DIR}/consumer)
add_test(NAME install_and_consume
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
          -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer -DWORK=${consumer_work}
          -DEXE=consumer "-DRUN=${mpiexec_list}|${MPIEXEC_NUMPROC_FLAG}|2"
          "-DARGS=${consumer_work}/out.cdb|@PREFIX@" "-DPUBLIC_HEADERS=${public_headers}"
          -DEXPECT_CSV=${consumer_work}/out.cdb/data.csv -DEXPECT_ROWS=3
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install_and_consume PROPERTIES
  ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)

file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/api_minimal.cpp CONTENT "${api_code}\n")
add_executable(api_minimal ${CMAKE_CURRENT_BINARY_DIR}/api_minimal.cpp)
target_link_libraries(api_minimal PRIVATE cinesched::cinesched)
add_mpi_test(api_minimal NP 2 TARGET api_minimal
             ARGS ${CMAKE_CURRENT_BINARY_DIR}/api_minimal.cdb)

# The Python module (python/) under mpiexec with Debian's python3, imported
# from its build directory.
if(CINESCHED_BUILD_PYTHON)
  set(python_env "${CINESCHED_MPI_ENV};PYTHONPATH=$<TARGET_FILE_DIR:cinesched_python>")
  add_test(NAME python_session_np2
    COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} 2 ${Python_EXECUTABLE}
            ${CMAKE_CURRENT_SOURCE_DIR}/python_session_test.py
            ${CMAKE_CURRENT_BINARY_DIR}/python_session)
  set_tests_properties(python_session_np2 PROPERTIES
    ENVIRONMENT "${python_env}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)
  # The same under MPI_THREAD_FUNNELED with Open MPI's default binding (a
  # core per rank: the tasks run on the thread that calls render()).
  add_test(NAME python_session_funneled_bound_np2
    COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} 2 --bind-to core ${Python_EXECUTABLE}
            ${CMAKE_CURRENT_SOURCE_DIR}/python_session_test.py
            ${CMAKE_CURRENT_BINARY_DIR}/python_session_funneled funneled)
  set_tests_properties(python_session_funneled_bound_np2 PROPERTIES
    ENVIRONMENT "${python_env}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)

  # cinesched.replay() and cinesched.study(): the CLI's figures, rows as dicts.
  add_test(NAME python_study_np2
    COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} 2 ${Python_EXECUTABLE}
            ${CMAKE_CURRENT_SOURCE_DIR}/python_study_test.py $<TARGET_FILE:cinesched>
            ${replay_trace} ${synth_tiny} ${CMAKE_CURRENT_BINARY_DIR}/python_study)
  set_tests_properties(python_study_np2 PROPERTIES
    ENVIRONMENT "${python_env}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi
    FIXTURES_REQUIRED "replay_trace;synth_tiny")

  # The Python twin of the in situ example: 3 rendered steps of 4 views, as
  # above, and the same database as the C++ example's, image for image.
  set(py_heat ${CMAKE_CURRENT_BINARY_DIR}/python_heat_insitu.cdb)
  string(REPLACE ";" "|" py_heat_cmd "${CINESCHED_MPIEXEC};${MPIEXEC_NUMPROC_FLAG};2;\
${Python_EXECUTABLE};${PROJECT_SOURCE_DIR}/examples/python/heat_insitu.py;${py_heat};20;10;4;64")
  add_test(NAME example_python_heat_insitu
    COMMAND ${CMAKE_COMMAND} "-DCMD=${py_heat_cmd}" -DEXPECT_RC=0
            "-DEXPECT_REGEX=step 0: 4 images|step 20: 4 images"
            -DEXPECT_CSV=${py_heat}/data.csv -DEXPECT_ROWS=12
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.cmake)
  set_tests_properties(example_python_heat_insitu PROPERTIES
    ENVIRONMENT "${python_env}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi
    FIXTURES_SETUP python_heat_db)
  find_program(CINESCHED_IDIFF idiff REQUIRED)  # openimageio-tools
  set_tests_properties(example_heat_insitu PROPERTIES FIXTURES_SETUP heat_db)
  add_test(NAME example_python_matches_cpp
    COMMAND ${CMAKE_COMMAND} -DA=${heat_work}/out.cdb -DB=${py_heat} -DIDIFF=${CINESCHED_IDIFF}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_databases.cmake)
  set_tests_properties(example_python_matches_cpp PROPERTIES
    FIXTURES_REQUIRED "heat_db;python_heat_db" TIMEOUT 60)

  # docs/API.md's Python program, extracted from the page like the C++ one.
  docs_code_block(python py_code)
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/api_python_minimal.py CONTENT "${py_code}\n")
  set(py_api_db ${CMAKE_CURRENT_BINARY_DIR}/api_python_minimal.cdb)
  string(REPLACE ";" "|" py_api_cmd "${CINESCHED_MPIEXEC};${MPIEXEC_NUMPROC_FLAG};2;\
${Python_EXECUTABLE};${CMAKE_CURRENT_BINARY_DIR}/api_python_minimal.py;${py_api_db}")
  add_test(NAME api_python_minimal_np2
    COMMAND ${CMAKE_COMMAND} "-DCMD=${py_api_cmd}" -DEXPECT_RC=0
            "-DEXPECT_REGEX=step 2: 4 images|12 images delivered"
            -DEXPECT_CSV=${py_api_db}/data.csv -DEXPECT_ROWS=12
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.cmake)
  set_tests_properties(api_python_minimal_np2 PROPERTIES
    ENVIRONMENT "${python_env}" RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)
endif()

# The fuzz targets and, in every build, the replay of their committed corpora.
add_subdirectory(fuzz)

# --- study: the factor matrix, its results and the paper's tables ---
cinesched_unit_test(study_test SOURCES study_test.cpp DEPS cinesched::study)
add_test(NAME study_end_to_end
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/study_cli_test.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/study_end_to_end ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG})
set_tests_properties(study_end_to_end PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 300)
# A rank that starts late and finds the file system changed must not split
# the ranks: every command resolves its inputs on one rank.
add_test(NAME delayed_rank
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/delayed_rank_test.sh $<TARGET_FILE:cinesched>
          ${CMAKE_CURRENT_BINARY_DIR}/delayed_rank ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG})
set_tests_properties(delayed_rank PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}"
                     RESOURCE_LOCK mpi TIMEOUT 300 LABELS mpi)
# replay's, run.json's and results.json's JSON against docs/schema/ (python3-jsonschema).
set_tests_properties(study_end_to_end PROPERTIES FIXTURES_SETUP study_results)
add_test(NAME json_schemas
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/schema_test.sh $<TARGET_FILE:cinesched>
          ${PROJECT_SOURCE_DIR}/docs/schema ${CMAKE_CURRENT_BINARY_DIR}/json_schemas
          ${replay_trace} ${CMAKE_CURRENT_BINARY_DIR}/replay_recorded.cdb/run.json ${synth_tiny}
          ${CMAKE_CURRENT_BINARY_DIR}/study_end_to_end/s/results.json)
set_tests_properties(json_schemas PROPERTIES
  FIXTURES_REQUIRED "replay_trace;synth_tiny;study_results" TIMEOUT 120)
add_test(NAME study_plots_labelled
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study_plots_test.py
          ${CMAKE_CURRENT_BINARY_DIR}/study_end_to_end/s)
set_tests_properties(study_plots_labelled PROPERTIES FIXTURES_REQUIRED study_results TIMEOUT 120)
cli_test(study_unknown_key RC 2 REGEX "phases\\[0\\]\\.camera: unknown key \\(allowed: "
         ARGS study --config ${CMAKE_CURRENT_SOURCE_DIR}/data/study_bad_key.json --out @OUT@)
cli_test(study_unknown_builtin RC 2 REGEX "--config: 'huge' is neither a file nor a built-in config \\(quick, paper\\)"
         ARGS study --config huge --out @OUT@)
cli_test(study_out_not_ours RC 2 REGEX "--out: '/etc' holds files this program did not write"
         ARGS study --config quick --out /etc)
# The whole config is checked, meshes and budgets included, before anything
# is written: the cli_expect check that no --out is left makes a rerun possible.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/study_budget_1.json
     "{\"budgets\": [\"1\"], \"images\": [2], \"resolutions\": [\"32x32\"], \"cells\": 8}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/study_mesh_missing.json
     "{\"workloads\": [\"mesh:/nonexistent/m.ply\"], \"images\": [2], \"cells\": 8}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/study_mesh_truncated.json
     "{\"workloads\": [\"mesh:${mesh_dir}/truncated.ply\"], \"images\": [2], \"cells\": 8}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/study_key_twice.json
     "{\"phases\": [{\"name\": \"a\", \"images\": [2], \"images\": [4]}]}")
cli_test(study_budget_too_small_np2 RC 2 NP 2
         REGEX "--config: phase 'main': traditional on 2 static images of 32x32 at 2 ranks, budget 1: budgets: the memory budget of 1 B per rank is below what one image needs"
         ARGS study --config ${CMAKE_CURRENT_BINARY_DIR}/study_budget_1.json --out @OUT@)
cli_test(study_mesh_missing_np2 RC 2 NP 2
         REGEX "--config: phase 'main': workloads: 'mesh:/nonexistent/m.ply': mesh file '/nonexistent/m.ply': cannot read it"
         ARGS study --config ${CMAKE_CURRENT_BINARY_DIR}/study_mesh_missing.json --out @OUT@)
cli_test(study_mesh_truncated RC 2
         REGEX "--config: phase 'main': workloads: .*truncated.ply': the file is truncated: it ends at byte [0-9]+, inside face 1 of 2"
         ARGS study --config ${CMAKE_CURRENT_BINARY_DIR}/study_mesh_truncated.json --out @OUT@)
set_tests_properties(cli_study_mesh_truncated PROPERTIES FIXTURES_REQUIRED mesh_files)
cli_test(study_key_twice RC 2 REGEX "--config: .*study_key_twice.json: phases\\[0\\]: the key 'images' is given twice"
         ARGS study --config ${CMAKE_CURRENT_BINARY_DIR}/study_key_twice.json --out @OUT@)
cli_test(study_config_device RC 2 REGEX "--config: '/dev/zero' is not a regular file"
         ARGS study --config /dev/zero --out @OUT@)

# cinesched recolour: an explorable database made static and browsable.
find_program(CINESCHED_IDIFF_RECOLOUR idiff REQUIRED)  # openimageio-tools
add_test(NAME recolour
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/recolour_test.sh $<TARGET_FILE:cinesched>
          ${CINESCHED_IDIFF_RECOLOUR} ${CMAKE_CURRENT_BINARY_DIR}/recolour ${CINESCHED_MPIEXEC}
          ${MPIEXEC_NUMPROC_FLAG})
set_tests_properties(recolour PROPERTIES ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi
                     TIMEOUT 120 FIXTURES_SETUP recoloured_db
                     PASS_REGULAR_EXPRESSION "6 images alike, a wrong map caught")

# --- the viewer every database gets (tasks/cinema_viewer.hpp), driven in a
# real browser: Debian's chromium, headless, from file:// ---
find_program(CINESCHED_CHROMIUM chromium)
find_program(CINESCHED_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(CINESCHED_CHROMIUM AND CINESCHED_SYSTEM_PYTHON)
  set(viewer_db ${CMAKE_CURRENT_BINARY_DIR}/viewer_cli.cdb)
  cli_test(viewer_db RC 0 NP 2 REGEX "Cinema database: "
           ARGS render --workload isosurface --images 12 --resolution 96x64 --cells 16
                --colour-map inferno --policy no-gather --out ${viewer_db})
  set_tests_properties(cli_viewer_db PROPERTIES FIXTURES_SETUP viewer_cli_db)
  add_test(NAME viewer_browser_cli
    COMMAND ${CINESCHED_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_browser_test.py
            ${CINESCHED_CHROMIUM} ${viewer_db})
  set_tests_properties(viewer_browser_cli PROPERTIES FIXTURES_REQUIRED viewer_cli_db TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "every image shown is the one its parameters name"
                       FAIL_REGULAR_EXPRESSION "FAIL ")
  add_test(NAME viewer_browser_recoloured
    COMMAND ${CINESCHED_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_browser_test.py
            ${CINESCHED_CHROMIUM} ${CMAKE_CURRENT_BINARY_DIR}/recolour/recoloured.cdb)
  set_tests_properties(viewer_browser_recoloured PROPERTIES FIXTURES_REQUIRED recoloured_db
                       TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "every image shown is the one its parameters name"
                       FAIL_REGULAR_EXPRESSION "FAIL ")
  # A Session's database of several time steps: the in situ example's.
  set_tests_properties(example_heat_insitu PROPERTIES FIXTURES_SETUP heat_db)
  add_test(NAME viewer_browser_session
    COMMAND ${CINESCHED_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_browser_test.py
            ${CINESCHED_CHROMIUM} ${heat_work}/out.cdb --expect-time)
  set_tests_properties(viewer_browser_session PROPERTIES FIXTURES_REQUIRED heat_db TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "every image shown is the one its parameters name"
                       FAIL_REGULAR_EXPRESSION "FAIL ")
endif()
