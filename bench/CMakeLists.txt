# filled in as the folder grows

# --- composite ---
# A plain MPI timing program (rank 0 prints a table), not Google Benchmark:
# run it under mpiexec -n 2 / -n 4.
add_executable(composite_bench composite_bench.cpp)
target_link_libraries(composite_bench PRIVATE cinesched::composite)

# --- runtime ---
# Google Benchmark with its own main (MPI_Init first); run with one rank:
#   mpiexec -n 1 bench/runtime_bench [--tasks=N]
add_executable(runtime_bench runtime_bench.cpp)
target_link_libraries(runtime_bench PRIVATE cinesched::runtime benchmark::benchmark TBB::tbb
                      MPI::MPI_CXX)

# Simulated image plans at 512 and 4096 ranks x 100 images: build, validate,
# simulate (no MPI, one core):
#   bench/simulator_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
add_executable(simulator_bench simulator_bench.cpp)
target_link_libraries(simulator_bench PRIVATE cinesched::runtime benchmark::benchmark)

# --- render ---
# Renderer against a bare Embree loop over the same rays, 1 and 2 threads:
#   bench/render_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE cinesched::render benchmark::benchmark)

# --- tasks ---
# A Session step's overhead beyond its tasks, against a bare Executor::run:
#   mpiexec -n 2 bench/session_bench [--steps 12] [--views 20] [--size 512]
add_executable(session_bench session_bench.cpp)
target_link_libraries(session_bench PRIVATE cinesched::session CLI11::CLI11)

# A CinemaSink's per-step cost as its database grows (docs/PERFORMANCE.md):
#   mpiexec -n 2 bench/sink_bench --out DIR [--steps 10000] [--views 10] [--size 64]
add_executable(sink_bench sink_bench.cpp)
target_link_libraries(sink_bench PRIVATE cinesched::session CLI11::CLI11)

# What embedding costs a host at start-up (shared objects, resident memory):
#   mpiexec -n 2 bench/footprint_mpi; ... footprint_callback; ... footprint_cinema
add_executable(footprint_mpi footprint.cpp)
target_compile_definitions(footprint_mpi PRIVATE FOOTPRINT_LEVEL=0)
target_link_libraries(footprint_mpi PRIVATE MPI::MPI_CXX)
add_executable(footprint_callback footprint.cpp)
target_compile_definitions(footprint_callback PRIVATE FOOTPRINT_LEVEL=1)
target_link_libraries(footprint_callback PRIVATE cinesched::cinesched)
add_executable(footprint_cinema footprint.cpp)
target_compile_definitions(footprint_cinema PRIVATE FOOTPRINT_LEVEL=2)
target_link_libraries(footprint_cinema PRIVATE cinesched::cinesched)

# --- end-to-end throughput on ParaView's wavelet contour ---
# bench/throughput.sh runs these three beside `cinesched render`:
#   wavelet_mesh --out wavelet.ply           the mesh (Wavelet source, contour at 157)
#   bare_rays --mesh wavelet.ply --rank R    bare Embree against the Renderer, one block
#   encode_rate --db DIR.cdb                 the PNG / OpenEXR encoder's own rate
#   codec_choices --db DIR.cdb               the encoders' settings against the others
add_executable(wavelet_mesh wavelet_mesh.cpp)
target_link_libraries(wavelet_mesh PRIVATE cinesched::render cinesched::runtime assimp::assimp
                      CLI11::CLI11)
add_executable(bare_rays bare_rays.cpp)
target_link_libraries(bare_rays PRIVATE cinesched::render CLI11::CLI11)
add_executable(encode_rate encode_rate.cpp)
target_link_libraries(encode_rate PRIVATE cinesched::tasks CLI11::CLI11)
# The codec module's EXR encoder, compiled in: the module exports only its
# entry point (the PNG encoder is the tasks library's).
add_executable(codec_choices codec_choices.cpp ${PROJECT_SOURCE_DIR}/tasks/exr_encoder.cpp)
target_link_libraries(codec_choices PRIVATE cinesched::tasks CLI11::CLI11
                      OpenImageIO::OpenImageIO)

# They cannot rot: each runs at a tiny size in the test suite (about 5 s in
# all here), on a 15-cell wavelet and 64x64 images.
if(CINESCHED_BUILD_TESTS)
  include(${PROJECT_SOURCE_DIR}/cmake/mpi_test.cmake)
  set(small_ply ${CMAKE_CURRENT_BINARY_DIR}/wavelet_small.ply)
  add_test(NAME bench_wavelet_mesh COMMAND wavelet_mesh --extent=-7,8 --out ${small_ply})
  set_tests_properties(bench_wavelet_mesh PROPERTIES FIXTURES_SETUP wavelet_small TIMEOUT 60
    PASS_REGULAR_EXPRESSION "contour at 157: [1-9][0-9]* triangles.*read back: [1-9]")
  add_test(NAME bench_bare_rays
    COMMAND bare_rays --mesh ${small_ply} --ranks 2 --rank 1 --views 2 --resolution 64x64
            --passes 1)
  set_tests_properties(bench_bare_rays PROPERTIES FIXTURES_REQUIRED wavelet_small TIMEOUT 60
    PASS_REGULAR_EXPRESSION "rank 1 of 2: [1-9][0-9]* triangles.*bare Embree .* render ratio")
  foreach(type static explorable)
    set(db ${CMAKE_CURRENT_BINARY_DIR}/wavelet_small_${type}.cdb)
    add_test(NAME bench_encode_rate_db_${type}
      COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} 2 $<TARGET_FILE:cinesched>
              --log-level warn render --workload mesh:${small_ply} --images 2
              --resolution 64x64 --type ${type} --policy no-gather --out ${db})
    set_tests_properties(bench_encode_rate_db_${type} PROPERTIES FIXTURES_REQUIRED wavelet_small
      FIXTURES_SETUP encode_db_${type} ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi
      TIMEOUT 60 LABELS mpi)
    add_test(NAME bench_encode_rate_${type}
      COMMAND encode_rate --db ${db} --repeat 1 --tmp ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(bench_encode_rate_${type} PROPERTIES FIXTURES_REQUIRED encode_db_${type}
      TIMEOUT 60 PASS_REGULAR_EXPRESSION "2 images of .* ms/image, [0-9.]+ MB/s")
  endforeach()
endif()

# --- IceT beside cinesched (docs/PERFORMANCE.md, "Compositing against IceT") ---
# Built only when CMake finds an IceT install (-DIceT_DIR=<its prefix>/lib);
# bench/icet_compare.sh runs it beside `cinesched render` on the same job.
find_package(IceT CONFIG QUIET)
if(IceT_FOUND)
  add_executable(icet_compare icet_compare.cpp)
  target_include_directories(icet_compare SYSTEM PRIVATE ${ICET_INCLUDE_DIRS})
  target_link_libraries(icet_compare PRIVATE cinesched::tasks cinesched::composite CLI11::CLI11
                        nlohmann_json::nlohmann_json IceTMPI IceTCore MPI::MPI_CXX)
  message(STATUS "IceT ${ICET_VERSION} found: building bench/icet_compare")
  if(CINESCHED_BUILD_TESTS)
    # At a tiny size, so that the driver cannot rot: IceT and cinesched agree
    # on every pixel of 4 static images at 2 and 3 ranks.
    foreach(np 2 3)
      set(dump ${CMAKE_CURRENT_BINARY_DIR}/icet_compare_dump_${np})
      add_test(NAME bench_icet_compare_dump_${np}
        COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${np} $<TARGET_FILE:cinesched>
                --log-level warn render --workload imbalanced --images 4 --resolution 64x48
                --compositor radix-k --policy render-then-composite --no-images
                --dump-subimages ${dump} --out ${dump}_run)
      set_tests_properties(bench_icet_compare_dump_${np} PROPERTIES
        FIXTURES_SETUP icet_dump_${np} ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi
        TIMEOUT 60 LABELS mpi)
      add_test(NAME bench_icet_compare_${np}
        COMMAND ${CINESCHED_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${np}
                $<TARGET_FILE:icet_compare> --dump ${dump} --passes 2)
      set_tests_properties(bench_icet_compare_${np} PROPERTIES
        FIXTURES_REQUIRED icet_dump_${np} ENVIRONMENT "${CINESCHED_MPI_ENV}" RESOURCE_LOCK mpi
        TIMEOUT 60 LABELS mpi
        PASS_REGULAR_EXPRESSION "mismatched pixels[^:]*: 0 of 2 x 12288")
    endforeach()
  endif()
else()
  message(STATUS "IceT not found: bench/icet_compare is not built (set IceT_DIR)")
endif()
