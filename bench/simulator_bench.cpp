// Building, validating and simulating whole image plans at scale: the
// simulator must time a 4096-rank, 100-image plan in seconds, so each rank's
// Scheduler may cost its share of the plan, never the whole of it.
//
// Plans are built here by hand in the shapes of two policies (no tasks/
// library, no images), 512x512 images of 8 bytes per pixel:
//   no_gather    per batch of --batch images (default 10): R(p,i) on every
//                rank p, one collective MC over all the batch's sub-images
//                whose outputs are owned round-robin (image i on rank
//                i % P), then W(p,batch) on each owner for its images
//   traditional  per image i: R(p,i) after C(i-1) on every rank, C(i) over
//                all R(*,i) producing the image on rank 0, W(i) on rank 0
// Each is simulated with 2 threads per rank under an unlimited budget and
// under the tightest one (the plan's largest sequential peak).
//
// Counters: build_s, validate_s, simulate_s per run (simulate validates
// again before it starts), tasks in the plan, simulated_s (the makespan),
// rss_MiB (peak RSS of the process so far: it only grows over the run).
//
//   build-sim/bench/simulator_bench --benchmark_repetitions=3
//       --benchmark_report_aggregates_only=true [--batch=K]
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/plan.hpp"
#include "runtime/simulator.hpp"

namespace cinesched {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kImages = 100;
constexpr std::uint64_t kImageBytes = 512ull * 512 * 8;
constexpr int kRenderPriority = 1, kWritePriority = 0;  // as the image plans set them
int g_batch = 10;

// The compositors' scratch bound of the image plans: three images' worth
// per image composited at once.
constexpr std::uint64_t composite_scratch(int images) { return 3 * kImageBytes * images; }

// R(p,i) and the sub-image it makes on p.
DataId add_render(Plan& plan, int p, int i, const std::vector<TaskId>& after) {
  DataId sub = plan.add_data(fmt::format("sub{}@{}", i, p), p, kImageBytes);
  plan.add_task({.kind = "render",
                 .name = fmt::format("R({},{})", p, i),
                 .rank = p,
                 .outputs = {sub},
                 .after = after,
                 .priority = kRenderPriority,
                 .args = {i}});
  return sub;
}

Plan no_gather(int ranks) {
  Plan plan(ranks);
  for (int first = 0; first < kImages; first += g_batch) {
    const int last = std::min(kImages, first + g_batch) - 1;
    Task mc{.kind = "multi_composite", .name = fmt::format("MC({}..{})", first, last)};
    mc.scratch_bytes = composite_scratch(last - first + 1);
    for (int i = first; i <= last; ++i) {
      for (int p = 0; p < ranks; ++p) mc.inputs.push_back(add_render(plan, p, i, {}));
    }
    std::map<int, std::vector<DataId>> owned;  // owner rank -> its images of the batch
    for (int i = first; i <= last; ++i) {
      DataId image = plan.add_data(fmt::format("img{}@{}", i, i % ranks), i % ranks, kImageBytes);
      mc.outputs.push_back(image);
      mc.args.push_back(i);
      owned[i % ranks].push_back(image);
    }
    plan.add_task(std::move(mc));
    for (auto& [p, images] : owned) {
      plan.add_task({.kind = "write",
                     .name = fmt::format("W({}..{})@{}", first, last, p),
                     .rank = p,
                     .inputs = std::move(images),
                     .priority = kWritePriority});
    }
  }
  return plan;
}

Plan traditional(int ranks) {
  Plan plan(ranks);
  std::vector<TaskId> after;
  for (int i = 0; i < kImages; ++i) {
    Task c{.kind = "composite", .name = fmt::format("C({})", i), .args = {i, 0}};
    c.scratch_bytes = composite_scratch(1);
    for (int p = 0; p < ranks; ++p) c.inputs.push_back(add_render(plan, p, i, after));
    DataId image = plan.add_data(fmt::format("img{}@0", i), 0, kImageBytes);
    c.outputs = {image};
    after = {plan.add_task(std::move(c))};
    plan.add_task({.kind = "write",
                   .name = fmt::format("W({})", i),
                   .rank = 0,
                   .inputs = {image},
                   .priority = kWritePriority,
                   .args = {i}});
  }
  return plan;
}

// Renders slower on some ranks (an imbalanced decomposition), compositing
// growing with the images in the collective, a fixed cost per image written.
class ShapeCosts : public CostSource {
 public:
  double seconds(const Plan& plan, TaskId id, int rank) const override {
    const Task& t = plan.task(id);
    if (t.kind == "render") return 0.05 * (1 + 0.1 * (rank % 7));
    if (t.kind == "write") return 0.01 * double(t.inputs.size());
    return 0.002 * double(t.outputs.size()) * (1 + 0.01 * (rank % 3));  // a composite
  }
};

struct Shape {
  const char* name;
  Plan (*build)(int ranks);
};
const Shape kShapes[] = {{"no_gather", no_gather}, {"traditional", traditional}};

double peak_rss_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB on Linux
}

// The tightest budget a shape runs under at `ranks`, from one untimed build.
std::uint64_t tightest_budget(const Shape& shape, int ranks) {
  static std::map<std::pair<const Shape*, int>, std::uint64_t> cache;
  auto [it, fresh] = cache.try_emplace({&shape, ranks}, 0);
  if (fresh) {
    const auto peaks = shape.build(ranks).sequential_peaks();
    it->second = *std::max_element(peaks.begin(), peaks.end());
  }
  return it->second;
}

void bm_simulate(benchmark::State& state, const Shape& shape) {
  const int ranks = int(state.range(0));
  const bool tight = state.range(1) != 0;
  const SimulatedMachine machine{
      .threads = 2, .memory_budget = tight ? tightest_budget(shape, ranks) : kUnlimitedBytes};
  const ShapeCosts costs;
  double build = 0, validate = 0, simulate_seconds = 0, makespan = 0;
  std::size_t tasks = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto plan = std::make_unique<Plan>(shape.build(ranks));
    const auto t1 = Clock::now();
    plan->validate();
    const auto t2 = Clock::now();
    SimulationResult result = simulate(*plan, costs, machine);
    const auto t3 = Clock::now();
    build += std::chrono::duration<double>(t1 - t0).count();
    validate += std::chrono::duration<double>(t2 - t1).count();
    simulate_seconds += std::chrono::duration<double>(t3 - t2).count();
    makespan = result.seconds;
    tasks = plan->tasks().size();
    benchmark::DoNotOptimize(result);
  }
  const double n = double(state.iterations());
  state.counters["build_s"] = build / n;
  state.counters["validate_s"] = validate / n;
  state.counters["simulate_s"] = simulate_seconds / n;
  state.counters["tasks"] = double(tasks);
  state.counters["simulated_s"] = makespan;
  state.counters["rss_MiB"] = peak_rss_mib();
}

void register_all() {
  for (const Shape& shape : kShapes) {
    benchmark::RegisterBenchmark((std::string(shape.name) + "/build_validate_simulate").c_str(),
                                 bm_simulate, std::cref(shape))
        ->ArgsProduct({{512, 4096}, {0, 1}})
        ->ArgNames({"ranks", "tight"})
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->Iterations(1);
  }
}

}  // namespace
}  // namespace cinesched

int main(int argc, char** argv) {
  // --batch=K (ours) is taken out before Google Benchmark sees the flags.
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--batch=", 8) == 0) {
      cinesched::g_batch = std::max(1, std::atoi(argv[i] + 8));
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  cinesched::register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
