// What a Session step costs beyond its tasks, on the reference in situ job:
// every rank hands in its own ~131k-triangle sphere, 20 cinema views at
// 512^2, no-gather, images delivered to an in-memory callback. Prints per
// step mode the median over steps of the whole step, the plan's run, and
// the overhead (step - run), beside the same plan run by a bare Executor.
//
//   mpiexec -n 2 bench/session_bench [--steps 12] [--views 20] [--size 512]
//       [--segments 256] [--policy no-gather] [--threads 0]
//       [--thread-level multiple|serialized|funneled|single]
// Launch modes: the Session takes what oneTBB allows the rank, so
// `mpiexec --bind-to core` (Open MPI's default binding) measures a rank
// whose tasks all run on the calling thread, `--bind-to none` one with
// workers; --thread-level is what the host initialises MPI with.
// No timing here is asserted: see docs/PERFORMANCE.md for the figures.
#include <malloc.h>
#include <mpi.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "bench/cinema_step.hpp"
#include "bench/median.hpp"
#include "policies/policy.hpp"
#include "runtime/executor.hpp"
#include "session/session.hpp"
#include "tasks/image_tasks.hpp"
#include "tasks/policy_plan.hpp"

namespace {

using namespace cinesched;
using bench::median;

// A UV sphere of 2 * segments^2 triangles in this rank's slab of the box,
// scalar = height.
TriangleMesh sphere(int rank, int ranks, int segments, float radius) {
  TriangleMesh m;
  const float cx = -1.0f + (2.0f * rank + 1.0f) / ranks;
  for (int i = 0; i <= segments; ++i) {
    const double theta = std::numbers::pi * i / segments;
    for (int j = 0; j <= segments; ++j) {
      const double phi = 2 * std::numbers::pi * j / segments;
      const float z = float(radius * std::cos(theta));
      m.positions.insert(m.positions.end(), {cx + float(radius * std::sin(theta) * std::cos(phi)),
                                             float(radius * std::sin(theta) * std::sin(phi)), z});
      m.scalars.push_back(z);
    }
  }
  const auto at = [&](int i, int j) { return std::uint32_t(i * (segments + 1) + j); };
  for (int i = 0; i < segments; ++i)
    for (int j = 0; j < segments; ++j) {
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

double max_over_ranks(double x) {
  double m = 0;
  MPI_Allreduce(&x, &m, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  return m;
}

}  // namespace

// The thread level named on the command line, read before MPI_Init_thread
// (CLI11 parses after it, when MPI may have changed argv).
int requested_level(int argc, char** argv) {
  const std::pair<const char*, int> levels[] = {{"single", MPI_THREAD_SINGLE},
                                                {"funneled", MPI_THREAD_FUNNELED},
                                                {"serialized", MPI_THREAD_SERIALIZED},
                                                {"multiple", MPI_THREAD_MULTIPLE}};
  for (int i = 1; i + 1 < argc; ++i)
    if (std::string(argv[i]) == "--thread-level")
      for (const auto& [name, level] : levels)
        if (std::string(argv[i + 1]) == name) return level;
  return MPI_THREAD_MULTIPLE;
}

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, requested_level(argc, argv), &provided);
  int steps = 12, views = 20, size = 512, segments = 256, threads = 0;
  std::string thread_level = "multiple";
  std::string policy = "no-gather";
  CLI::App app{"Session per-step overhead"};
  app.add_option("--steps", steps)->check(CLI::Range(3, 10000));
  app.add_option("--views", views)->check(CLI::Range(1, 10000));
  app.add_option("--size", size)->check(CLI::Range(16, 8192));
  app.add_option("--segments", segments)->check(CLI::Range(4, 4096));
  app.add_option("--policy", policy);
  app.add_option("--threads", threads);
  app.add_option("--thread-level", thread_level, "the level the host initialises MPI with")
      ->check(CLI::IsMember({"single", "funneled", "serialized", "multiple"}));
  bool host_mallopt = false;
  app.add_flag("--host-mallopt", host_mallopt,
               "the host keeps freed memory in its heap, as the CLI does (tools/main.cpp)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    MPI_Finalize();
    return app.exit(e);
  }
  if (host_mallopt) {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
    mallopt(M_ARENA_MAX, 1);
  }
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const Box box{{-1, -1, -1}, {1, 1, 1}};
  const float radius = 0.8f / ranks;
  const TriangleMesh mesh = sphere(rank, ranks, segments, radius);
  std::atomic<long> delivered{0};

  if (rank == 0) {
    std::printf("%d ranks, %zu triangles per rank, %d views at %dx%d, %s, %d steps (median)\n",
                ranks, mesh.triangle_count(), views, size, size, policy.c_str(), steps);
    std::printf("MPI thread level %s (provided %d)\n", thread_level.c_str(), provided);
    std::printf("%-22s %9s %9s %9s %10s %8s %9s %12s %8s\n", "mode", "first s", "step s", "run s",
                "overhead s", "overhd%", "BVH s", "faults/step", "threads");
  }
  StepInput step = bench::cinema_step(mesh, box, views, size);

  for (const bool changing : {false, true}) {
    Session session(MPI_COMM_WORLD, {.policy = find_policy(policy), .threads = threads});
    session.add_sink(callback_sink([&](const ImageEvent&) { ++delivered; }));
    std::vector<double> total, run, over, bvh, faults;
    double first = 0;
    StepReport r;
    for (int s = 0; s < steps; ++s) {
      step.time = s;
      step.geometry_changed = changing || s == 0;
      const long f0 = minor_faults();
      r = session.render(step);
      const double f = max_over_ranks(double(minor_faults() - f0));
      if (s == 0) {  // the first step builds everything: cold
        first = r.seconds;
        continue;
      }
      total.push_back(r.seconds);
      run.push_back(r.run_seconds);
      over.push_back(r.seconds - r.run_seconds);
      bvh.push_back(r.bvh_seconds);
      faults.push_back(f);
    }
    if (rank == 0) {
      std::printf("%-22s %9.4f %9.4f %9.4f %10.6f %7.1f%% %9.4f %12.0f %5d%s\n",
                  changing ? "session, new geometry" : "session, same geometry", first,
                  median(total), median(run), median(over), 100 * median(over) / median(total),
                  median(bvh), median(faults), r.threads,
                  r.tasks_on_calling_thread ? " (caller)" : "");
    }
  }

  // Time-budget mode: budgets of 75, 50 and 25 % of a full step; how many
  // views the model let in, and how close the step came to its budget.
  {
    Session session(MPI_COMM_WORLD, {.policy = find_policy(policy), .threads = threads});
    session.add_sink(callback_sink([&](const ImageEvent&) { ++delivered; }));
    step.geometry_changed = true;
    step.time_budget_seconds = 1e9;
    session.render(step);
    step.geometry_changed = false;
    const double full = session.render(step).seconds;  // measured, steady
    if (rank == 0)
      std::printf(
          "\ntime budget (full step %.4f s): fraction, views, predicted s, step s, step/budget\n",
          full);
    for (const double fraction : {0.75, 0.5, 0.25}) {
      step.time_budget_seconds = fraction * full;
      std::vector<double> seconds, predicted, images;
      for (int s = 0; s < steps; ++s) {
        const StepReport r = session.render(step);
        seconds.push_back(r.seconds);
        predicted.push_back(r.predicted_seconds);
        images.push_back(r.images);
      }
      if (rank == 0)
        std::printf("  %.2f %4.0f %9.4f %9.4f %6.2f\n", fraction, median(images), median(predicted),
                    median(seconds), median(seconds) / step.time_budget_seconds);
    }
    step.time_budget_seconds = 0;
  }

  // The same plan and bodies, run by a bare Executor: what a host driving
  // the engine directly pays per step.
  {
    Executor exec(Comm(MPI_COMM_WORLD), {.threads = threads});
    CompositeContext compositing(exec.comm());
    std::unique_ptr<Renderer> renderer;
    exec.arena().execute([&] { renderer = std::make_unique<Renderer>(mesh); });
    Job job;
    job.images = views;
    job.width = job.height = size;
    const PlanRequest request = job.plan_request(ranks);
    const PolicyPlan planned = find_policy(policy).make_plan(request);
    ImageOutput output;
    output.on_image = [&](int, const Image&) { ++delivered; };
    std::vector<double> run, faults;
    for (int s = 0; s < steps; ++s) {
      ImageTaskCounters counters;
      TaskBodies bodies = image_task_bodies(request, *renderer, step.views, step.colouring,
                                            compositing, output, counters);
      MPI_Barrier(MPI_COMM_WORLD);
      const long f0 = minor_faults();
      const auto t0 = std::chrono::steady_clock::now();
      exec.run(planned.plan, bodies);
      const double t = max_over_ranks(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      const double f = max_over_ranks(double(minor_faults() - f0));
      if (s == 0) continue;
      run.push_back(t);
      faults.push_back(f);
    }
    if (rank == 0) {
      std::printf("%-22s %9s %9.4f %9.4f %10s %8s %9s %12.0f\n", "bare Executor::run", "-",
                  median(run), median(run), "-", "-", "-", median(faults));
    }
  }
  MPI_Finalize();
  return 0;
}
