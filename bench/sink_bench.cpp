// What a CinemaSink costs per step as its database grows: a Session of
// --steps steps (--views cinema views at --size^2, no-gather, the same
// small geometry per rank every step) writing one time_steps database. Prints
// the per-step wall time of render() (slowest rank), its part beyond the
// plan's tasks (the sinks' begin and end, where data.csv is published), and
// the image writes (inside the tasks), as medians over windows of steps,
// with the ratio of the last window to the first; then the files per
// directory of the database.
//
//   mpiexec -n 2 bench/sink_bench --out DIR [--steps 10000] [--views 10] [--size 64]
//
// --first-cycle, --restart-cycle and --kill-at-cycle make it the host of
// tests/sink_killed_step.sh: a run killed (SIGKILL on rank 0, once the
// CinemaSink wrote an image of that cycle) and one that continues it.
// No timing here is asserted: see docs/PERFORMANCE.md for the figures.
#include <mpi.h>
#include <tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <vector>

#include "bench/cinema_step.hpp"
#include "bench/median.hpp"
#include "policies/policy.hpp"
#include "render/decomposition.hpp"
#include "render/workload.hpp"
#include "session/session.hpp"
#include "tasks/cinema_sink.hpp"

namespace {

using namespace cinesched;
using bench::median;

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  // This host, like the CLI, lets oneTBB run the workers asked for.
  tbb::global_control workers(tbb::global_control::max_allowed_parallelism, 256);
  int steps = 10000, views = 10, size = 64, threads = 1;
  std::int64_t first_cycle = 0, kill_at = -1;
  std::optional<std::int64_t> restart;
  std::string out;
  CLI::App app{"CinemaSink per-step cost as the database grows"};
  app.add_option("--out", out, "the database directory")->required();
  app.add_option("--steps", steps)->check(CLI::Range(1, 10000000));
  app.add_option("--views", views)->check(CLI::Range(1, 10000));
  app.add_option("--size", size)->check(CLI::Range(8, 8192));
  app.add_option("--threads", threads);
  app.add_option("--first-cycle", first_cycle, "the first step's cycle (time = cycle / 1000)");
  app.add_option("--restart-cycle", restart, "continue the database at this cycle");
  app.add_option("--kill-at-cycle", kill_at, "SIGKILL rank 0 within the step of this cycle");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    MPI_Finalize();
    return app.exit(e);
  }
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const Box box{{-1, -1, -1}, {1, 1, 1}};
  // The CLI's balanced workload, small: the sink's cost is what is measured.
  const TriangleMesh mesh =
      build_workload(parse_workload("balanced"), Decomposition(ranks, 8, box), rank);
  StepInput step = bench::cinema_step(mesh, box, views, size);

  std::vector<double> wall, beyond, write;
  {
    Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = threads});
    session.add_sink(
        std::make_shared<CinemaSink>(out, CinemaSinkOptions{.restart_cycle = restart}));
    // After the CinemaSink: its image of the cycle is written when this runs.
    session.add_sink(callback_sink([&](const ImageEvent& e) {
      if (e.step.cycle == kill_at && rank == 0) std::raise(SIGKILL);
    }));
    for (int s = 0; s < steps; ++s) {
      step.cycle = first_cycle + s;
      step.time = double(step.cycle) / 1000;
      step.geometry_changed = s == 0;
      const StepReport r = session.render(step);
      wall.push_back(r.seconds);
      beyond.push_back(r.seconds - r.run_seconds);
      write.push_back(r.write_seconds);
      if (rank == 0 && steps >= 1000 && (s + 1) % (steps / 10) == 0)
        std::fprintf(stderr, "step %d of %d\n", s + 1, steps);
    }
  }
  if (rank == 0 && steps >= 200) {
    std::printf("%d ranks, %d views at %dx%d, %d threads per rank, %d steps\n", ranks, views, size,
                size, threads, steps);
    std::printf("%-16s %10s %12s %10s\n", "steps", "step ms", "beyond ms", "write ms");
    for (int s = 0; s < 2; ++s) {  // cold: the first step stages and swaps the database in
      std::printf("%6d%-10s %10.3f %12.3f %10.3f\n", s, "", 1e3 * wall[s], 1e3 * beyond[s],
                  1e3 * write[s]);
    }
    const int last = steps - 100, middle = steps / 2;
    std::vector<std::pair<int, int>> windows{{10, 100}, {last, steps}};
    if (middle > 100 && middle + 100 < last)
      windows.insert(windows.begin() + 1, {middle, middle + 100});
    for (const auto& [from, to] : windows) {
      auto of = [&](const std::vector<double>& v) {
        return 1e3 * median({v.begin() + from, v.begin() + to});
      };
      std::printf("%6d-%-9d %10.3f %12.3f %10.3f\n", from, to, of(wall), of(beyond), of(write));
    }
    auto ratio = [&](const std::vector<double>& v) {
      return median({v.begin() + last, v.end()}) / median({v.begin() + 10, v.begin() + 100});
    };
    std::printf("last/first %5.2f (step) %5.2f (beyond the tasks)\n", ratio(wall), ratio(beyond));
    std::map<std::filesystem::path, int> files;
    for (const auto& e : std::filesystem::recursive_directory_iterator(out)) {
      files[e.path().parent_path()] += 1;
    }
    int most = 0;
    std::filesystem::path fullest;
    for (const auto& [dir, n] : files) {
      if (n > most) most = n, fullest = dir;
    }
    std::printf("%zu directories; the fullest, %s, holds %d entries; %s holds %d\n", files.size(),
                std::filesystem::relative(fullest, out).c_str(), most,
                (std::filesystem::path(out) / "images").c_str(),
                files[std::filesystem::path(out) / "images"]);
  }
  MPI_Finalize();
  return 0;
}
