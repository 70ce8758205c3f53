// Scheduling overhead of cinesched's runtime per task and per edge, on graphs
// of ~10^5 empty-bodied tasks, against a oneTBB flow graph with the same
// edges in a task_arena of the same thread count, plus the single-threaded
// pieces so the cost can be attributed:
//   <graph>/plan_build_validate   build the Plan (names, items) and validate it
//   <graph>/validate_only         Plan::validate on a built plan
//   <graph>/scheduler_only        Scheduler construction + a drain, no threads
//   <graph>/cinesched/threads:T   Executor::run, T workers + the calling thread
//   <graph>/tbb_flow/threads:T    prebuilt continue_node graph: try_put + wait
//   <graph>/tbb_flow_build/...    the same, building the flow graph every run
//
// Graphs (N = --tasks, default 100000):
//   chain      T0 -> T1 -> ... -> T(N-1)                 N-1 edges
//   fan        S -> {M1..M(N-2)} -> J                    2(N-2) edges
//   render     per image, kRenders local "render" tasks (a rank's share of
//              kRenders ranks) each producing a 1 KiB item, all feeding one
//              collective "composite" per image, which on one rank runs on
//              the executor's calling thread; renders of earlier images have
//              higher priority, as the image plans set it.  8 edges per 9 tasks
//
// Counters ns/task and ns/edge are wall time of one whole run divided by the
// graph's tasks or edges, computed from the measured wall time, not CPU time:
// the benchmark thread sleeps while workers run. Executor::run builds its
// Scheduler (validation, dependency counts, sequential peak) every time, so
// `tbb_flow_build` is the like-for-like figure and `tbb_flow` the floor.
// The flow graph has no priorities and no collective ordering.
//
//   mpiexec -n 1 build/bench/runtime_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true [--tasks=N]   (quote the _min rows)
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <mpi.h>
#include <tbb/flow_graph.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "runtime/comm.hpp"
#include "runtime/executor.hpp"
#include "runtime/plan.hpp"
#include "runtime/scheduler.hpp"

namespace cinesched {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kRenders = 8;  // render tasks per image (one per simulated rank)
std::size_t g_tasks = 100000;

struct Graph {
  const char* name;
  std::function<Plan(std::size_t)> build;
};

Plan chain(std::size_t n) {
  Plan plan(1);
  for (std::size_t i = 0; i < n; ++i) {
    Task t{.kind = "node", .name = "T" + std::to_string(i), .rank = 0};
    if (i > 0) t.after = {TaskId(i - 1)};
    plan.add_task(std::move(t));
  }
  return plan;
}

Plan fan(std::size_t n) {
  Plan plan(1);
  TaskId source = plan.add_task({.kind = "node", .name = "S", .rank = 0});
  Task join{.kind = "node", .name = "J", .rank = 0};
  join.after.reserve(n - 2);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    join.after.push_back(plan.add_task(
        {.kind = "node", .name = "M" + std::to_string(i), .rank = 0, .after = {source}}));
  }
  plan.add_task(std::move(join));
  return plan;
}

Plan render(std::size_t n) {
  Plan plan(1);
  const std::size_t images = n / (kRenders + 1);
  for (std::size_t i = 0; i < images; ++i) {
    Task composite{.kind = "composite", .name = "C" + std::to_string(i)};
    for (int p = 0; p < kRenders; ++p) {
      std::string tag = std::to_string(i) + "," + std::to_string(p);
      DataId d = plan.add_data("img(" + tag + ")", 0, 1024);
      plan.add_task({.kind = "render",
                     .name = "R(" + tag + ")",
                     .rank = 0,
                     .outputs = {d},
                     .priority = int(images - i)});
      composite.inputs.push_back(d);
    }
    plan.add_task(std::move(composite));
  }
  return plan;
}

const Graph kGraphs[] = {{"chain", chain}, {"fan", fan}, {"render", render}};

// Edges as the flow graph sees them: producer of each input, then `after`.
std::vector<std::vector<TaskId>> predecessors(const Plan& plan) {
  std::vector<std::vector<TaskId>> preds(plan.tasks().size());
  for (TaskId id = 0; id < plan.tasks().size(); ++id) {
    const Task& t = plan.task(id);
    for (DataId in : t.inputs) preds[id].push_back(plan.producer(in));
    for (TaskId dep : t.after) preds[id].push_back(dep);
  }
  return preds;
}

std::size_t edge_count(const Plan& plan) {
  std::size_t edges = 0;
  for (const Task& t : plan.tasks()) edges += t.inputs.size() + t.after.size();
  return edges;
}

void set_counters(benchmark::State& state, const Plan& plan, double seconds) {
  const double per_run = seconds * 1e9 / double(state.iterations());
  state.counters["tasks"] = double(plan.tasks().size());
  state.counters["ns/task"] = per_run / double(plan.tasks().size());
  state.counters["ns/edge"] = per_run / double(edge_count(plan));
}

const Plan& cached_plan(const Graph& g) {
  static std::vector<std::unique_ptr<Plan>> cache(std::size(kGraphs));
  auto& slot = cache[&g - kGraphs];
  if (!slot) slot = std::make_unique<Plan>(g.build(g_tasks));
  return *slot;
}

void bm_cinesched(benchmark::State& state, const Graph& g) {
  const Plan& plan = cached_plan(g);
  const int threads = int(state.range(0));
  TaskBodies bodies{{"node", [](TaskContext&) {}},
                    {"render", [](TaskContext&) {}},
                    {"composite", [](TaskContext&) {}}};
  Executor exec(Comm(MPI_COMM_WORLD), {.threads = threads});
  double seconds = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    RunReport report = exec.run(plan, bodies);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    benchmark::DoNotOptimize(report);
  }
  set_counters(state, plan, seconds);
}

using Node = tbb::flow::continue_node<tbb::flow::continue_msg>;

struct FlowGraph {
  tbb::flow::graph graph;
  std::vector<std::unique_ptr<Node>> nodes;
  std::vector<Node*> roots;

  FlowGraph(const Plan& plan, const std::vector<std::vector<TaskId>>& preds) {
    nodes.reserve(plan.tasks().size());
    for (std::size_t i = 0; i < plan.tasks().size(); ++i) {
      nodes.push_back(std::make_unique<Node>(graph, [](const tbb::flow::continue_msg&) {}));
    }
    for (std::size_t i = 0; i < preds.size(); ++i) {
      if (preds[i].empty()) roots.push_back(nodes[i].get());
      for (TaskId p : preds[i]) tbb::flow::make_edge(*nodes[p], *nodes[i]);
    }
  }
  void run() {
    for (Node* r : roots) r->try_put(tbb::flow::continue_msg{});
    graph.wait_for_all();
  }
};

// `build`: construct the flow graph inside every timed run, not once.
void bm_tbb(benchmark::State& state, const Graph& g, bool build) {
  const Plan& plan = cached_plan(g);
  const int threads = int(state.range(0));
  const auto preds = predecessors(plan);
  // mpiexec may bind the rank to one core, which caps oneTBB's default
  // parallelism; ask for the threads explicitly, as the Executor does.
  tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism, threads + 1);
  tbb::task_arena arena(threads);  // one slot for this thread, threads-1 workers
  double seconds = 0;
  arena.execute([&] {
    std::unique_ptr<FlowGraph> prebuilt;
    if (!build) prebuilt = std::make_unique<FlowGraph>(plan, preds);
    for (auto _ : state) {
      auto t0 = Clock::now();
      if (build) {
        FlowGraph fg(plan, preds);
        fg.run();
      } else {
        prebuilt->run();
      }
      seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    }
  });
  set_counters(state, plan, seconds);
}

// Plan construction (tasks, names, items) and validation, one thread.
void bm_plan(benchmark::State& state, const Graph& g) {
  double seconds = 0;
  auto last = std::make_unique<Plan>(g.build(g_tasks));  // warm-up, untimed
  for (auto _ : state) {
    auto t0 = Clock::now();
    auto plan = std::make_unique<Plan>(g.build(g_tasks));
    plan->validate();
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    last = std::move(plan);  // the previous one dies outside the timed region
  }
  set_counters(state, *last, seconds);
}

// Plan::validate alone on a built plan (every Scheduler runs it).
void bm_validate(benchmark::State& state, const Graph& g) {
  const Plan& plan = cached_plan(g);
  double seconds = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    plan.validate();
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  set_counters(state, plan, seconds);
}

// The Scheduler alone, no threads: construction (validation, dependency
// counts, sequential peak) and a drain that finishes each task as it pops.
void bm_scheduler(benchmark::State& state, const Graph& g) {
  const Plan& plan = cached_plan(g);
  double seconds = 0;
  for (auto _ : state) {
    auto t0 = Clock::now();
    Scheduler s(plan, 0, kUnlimitedBytes);
    while (!s.all_finished()) {
      while (auto id = s.pop_local()) s.finish(*id);
      while (auto id = s.pop_collective()) s.finish(*id);
    }
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  set_counters(state, plan, seconds);
}

// With --benchmark_repetitions the "min" aggregate is the figure to quote on
// a shared machine: other load only ever adds time.
benchmark::internal::Benchmark* common(benchmark::internal::Benchmark* b) {
  return b->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->ComputeStatistics("min", [](const std::vector<double>& v) {
        return *std::min_element(v.begin(), v.end());
      });
}

void register_all() {
  for (const Graph& g : kGraphs) {
    std::string n = g.name;
    common(
        benchmark::RegisterBenchmark((n + "/plan_build_validate").c_str(), bm_plan, std::cref(g)));
    common(benchmark::RegisterBenchmark((n + "/validate_only").c_str(), bm_validate, std::cref(g)));
    common(
        benchmark::RegisterBenchmark((n + "/scheduler_only").c_str(), bm_scheduler, std::cref(g)));
    for (int threads : {1, 2}) {
      common(benchmark::RegisterBenchmark((n + "/cinesched").c_str(), bm_cinesched, std::cref(g)))
          ->Arg(threads)
          ->ArgName("threads");
      common(benchmark::RegisterBenchmark((n + "/tbb_flow").c_str(), bm_tbb, std::cref(g), false))
          ->Arg(threads)
          ->ArgName("threads");
      common(
          benchmark::RegisterBenchmark((n + "/tbb_flow_build").c_str(), bm_tbb, std::cref(g), true))
          ->Arg(threads)
          ->ArgName("threads");
    }
  }
}

}  // namespace
}  // namespace cinesched

int main(int argc, char** argv) {
  // Keep freed memory in the process: otherwise glibc returns the big arrays
  // of one run to the kernel and the next run pays its page faults again,
  // which on this VM is noise larger than the scheduling cost measured here.
  // Applies to both runtimes alike.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  // --tasks=N (ours) is taken out before Google Benchmark sees the flags.
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--tasks=", 8) == 0) {
      cinesched::g_tasks = std::strtoull(argv[i] + 8, nullptr, 10);
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  if (cinesched::g_tasks < 9) cinesched::g_tasks = 9;  // one image of the render graph
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    MPI_Finalize();
    return 1;
  }
  cinesched::register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  MPI_Finalize();
  return 0;
}
