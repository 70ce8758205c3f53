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
target_link_libraries(session_bench PRIVATE cinesched::policies CLI11::CLI11)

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

# --- issue 14: end-to-end throughput on ParaView's wavelet contour ---
# bench/throughput.sh runs these three beside `cinesched render`:
#   wavelet_mesh --out wavelet.ply           the mesh (Wavelet source, contour at 157)
#   bare_rays --mesh wavelet.ply --rank R    bare Embree against the Renderer, one block
#   encode_rate --db DIR.cdb                 the PNG / OpenEXR encoder's own rate
add_executable(wavelet_mesh wavelet_mesh.cpp)
target_link_libraries(wavelet_mesh PRIVATE cinesched::render assimp::assimp CLI11::CLI11)
add_executable(bare_rays bare_rays.cpp)
target_link_libraries(bare_rays PRIVATE cinesched::render CLI11::CLI11)
add_executable(encode_rate encode_rate.cpp)
target_link_libraries(encode_rate PRIVATE cinesched::tasks CLI11::CLI11)
