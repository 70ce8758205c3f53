// Render throughput of cinesched::Renderer against a bare Embree loop over the
// same rays (same BVH settings, tiles, packets, ray set-up and FTZ/DAZ), so the
// ratio is what shading and image writes cost. Counter Mrays is a rate
// (printed Mrays=N/s): million primary rays per second of wall time.
//
//   render_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench/bare_embree.hpp"
#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"

namespace cinesched {
namespace {

constexpr int kSize = 1024;
constexpr int kViews = 8;
const Box kUnit{{0, 0, 0}, {1, 1, 1}};

// Cell counts giving about 1M triangles on one rank: the balanced cube has
// 12 * 289^2 = 1,002,252; the isosurface about 1.0M at 213^3 cells. The
// block is one rank's part of that isosurface among 8 (a corner block):
// what footprint culling is for, as each rank of a real run renders a block.
struct Workload {
  const char* label;
  const char* name;
  int cells;
  int ranks = 1;
};
constexpr Workload kWorkloads[] = {{"balanced", "balanced", 289},
                                   {"isosurface", "isosurface", 213},
                                   {"block", "isosurface", 213, 8}};
constexpr int kWorkloadCount = int(std::size(kWorkloads));

struct Scene {
  TriangleMesh mesh;
  std::vector<View> views;
};

const Scene& scene(int index) {
  static std::map<int, Scene> cache;
  auto it = cache.find(index);
  if (it == cache.end()) {
    const Workload& w = kWorkloads[index];
    Scene s;
    s.mesh = build_workload(parse_workload(w.name), Decomposition(w.ranks, w.cells, kUnit), 0);
    s.views = make_views(CameraSetKind::cinema, kViews, kUnit, kSize, kSize);
    it = cache.emplace(index, std::move(s)).first;
  }
  return it->second;
}

void set_labels(benchmark::State& state, const Scene& s, std::size_t rays, double coverage) {
  state.counters["Mrays"] = benchmark::Counter(double(rays) / 1e6, benchmark::Counter::kIsRate);
  state.counters["coverage"] = coverage;
  state.counters["triangles"] = double(s.mesh.triangle_count());
  state.SetLabel(std::string(kWorkloads[state.range(0)].label) + " " +
                 std::to_string(state.range(1)) + "T");
}

void BM_Renderer(benchmark::State& state, ImageType type, bool cull = true) {
  const Scene& s = scene(int(state.range(0)));
  tbb::task_arena arena(int(state.range(1)));
  std::unique_ptr<Renderer> renderer;
  arena.execute([&] { renderer = std::make_unique<Renderer>(s.mesh); });
  renderer->set_footprint_culling(cull);
  Image image(type, kSize, kSize);
  std::size_t rays = 0, view = 0;
  for (auto _ : state) {
    arena.execute([&] { renderer->render(s.views[view % kViews], image); });
    benchmark::ClobberMemory();
    rays += image.pixels();
    ++view;
  }
  // Share of rays that hit, over the views the loop cycles through.
  std::size_t hits = 0;
  for (const View& v : s.views) {
    arena.execute([&] { renderer->render(v, image); });
    hits += std::size_t(std::count_if(image.depth().begin(), image.depth().end(),
                                      [](float z) { return z != kBackgroundDepth; }));
  }
  set_labels(state, s, rays, double(hits) / double(kViews * image.pixels()));
}

void BM_RendererStatic(benchmark::State& state) { BM_Renderer(state, ImageType::static_color); }
void BM_RendererExplorable(benchmark::State& state) { BM_Renderer(state, ImageType::explorable); }
// What footprint culling saves: every pixel traced.
void BM_RendererStaticEveryPixel(benchmark::State& state) {
  BM_Renderer(state, ImageType::static_color, false);
}

void BM_BareEmbree(benchmark::State& state) {
  const Scene& s = scene(int(state.range(0)));
  tbb::task_arena arena(int(state.range(1)));
  std::unique_ptr<BareEmbree> bare;
  arena.execute([&] { bare = std::make_unique<BareEmbree>(s.mesh); });
  std::size_t rays = 0, view = 0;
  for (auto _ : state) {
    std::size_t h = 0;
    arena.execute([&] { h = bare->trace(s.views[view % kViews], kSize, kSize); });
    benchmark::DoNotOptimize(h);
    rays += std::size_t(kSize) * kSize;
    ++view;
  }
  std::size_t hits = 0;
  for (const View& v : s.views) arena.execute([&] { hits += bare->trace(v, kSize, kSize); });
  set_labels(state, s, rays, double(hits) / (double(kViews) * kSize * kSize));
}

}  // namespace
}  // namespace cinesched

// Registered per (workload, threads) so each bare row runs right before the
// renderer rows it is compared with, under the same machine load.
int main(int argc, char** argv) {
  using namespace cinesched;
  for (int w = 0; w < kWorkloadCount; ++w) {
    for (int threads = 1; threads <= 2; ++threads) {
      for (auto [name, fn] :
           {std::pair{"BareEmbree", &BM_BareEmbree},
            std::pair{"RendererStatic", &BM_RendererStatic},
            std::pair{"RendererExplorable", &BM_RendererExplorable},
            std::pair{"RendererStaticEveryPixel", &BM_RendererStaticEveryPixel}}) {
        benchmark::RegisterBenchmark(name, fn)
            ->Args({w, threads})
            ->ArgNames({"workload", "threads"})
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
      }
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
