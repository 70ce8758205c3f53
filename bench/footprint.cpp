// What embedding cinesched costs a host at start-up: shared objects mapped,
// resident memory and time, for three hosts built from this one file:
//   footprint_mpi       MPI only (the baseline every host pays anyway)
//   footprint_callback  + a Session rendering into an in-memory callback
//   footprint_cinema    + a CinemaSink (image files: OpenImageIO's codecs)
//   mpiexec -n 2 bench/footprint_callback
// Rank 0 (which writes every image) and the last rank (which writes none)
// print one line per stage; the figures go in docs/PERFORMANCE.md.
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>
#include <string>

#if FOOTPRINT_LEVEL >= 1
#include <cinesched/policies/policy.hpp>
#include <cinesched/session/session.hpp>
#endif
#if FOOTPRINT_LEVEL >= 2
#include <cinesched/tasks/cinema_sink.hpp>
#endif

namespace {

const auto started = std::chrono::steady_clock::now();

// Shared objects mapped into this process, and its resident set in MiB.
void report(int rank, int ranks, const char* stage) {
  std::set<std::string> objects;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);) {
    const auto slash = line.find('/');
    if (slash != std::string::npos && line.find(".so", slash) != std::string::npos)
      objects.insert(line.substr(slash));
  }
  double rss_mib = 0;
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) rss_mib = std::stod(line.substr(6)) / 1024.0;
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  // The root writes every image under traditional; the last rank none.
  for (int r : {0, ranks - 1}) {
    if (rank == r)
      std::printf("rank %d %-24s %4zu shared objects  %7.1f MiB resident  %8.1f ms since main\n",
                  rank, stage, objects.size(), rss_mib, ms);
    std::fflush(stdout);
    MPI_Barrier(MPI_COMM_WORLD);
    if (ranks == 1) break;
  }
}

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  report(rank, ranks, "after MPI_Init");
#if FOOTPRINT_LEVEL >= 1
  {
    // traditional: every image is written by rank 0, none by the others.
    cinesched::Session session(MPI_COMM_WORLD, {.policy = cinesched::find_policy("traditional")});
    session.add_sink(cinesched::callback_sink([](const cinesched::ImageEvent&) {}));
#if FOOTPRINT_LEVEL >= 2
    session.add_sink(std::make_shared<cinesched::CinemaSink>(argc > 1 ? argv[1] : "footprint.cdb"));
#endif
    report(rank, ranks, "after the Session");
    const std::vector<float> positions = {-0.5f, -0.5f, 0, 0.5f, -0.5f, 0, 0, 0.5f, 0};
    const std::vector<std::uint32_t> indices = {0, 1, 2};
    cinesched::StepInput step;
    step.mesh = {positions, indices, {}};
    step.views = cinesched::make_views(cinesched::CameraSetKind::cinema, 4, step.bounds, 64, 64);
    step.width = step.height = 64;
    session.render(step);
    report(rank, ranks, "after a first step");
  }
#endif
  MPI_Finalize();
  return 0;
}
