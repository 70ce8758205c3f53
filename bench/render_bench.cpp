// Render throughput of cinesched::Renderer against a bare Embree loop over the
// same rays (same BVH settings, tiles, packets, ray set-up and FTZ/DAZ), so the
// ratio is what shading and image writes cost. Counter Mrays is a rate
// (printed Mrays=N/s): million primary rays per second of wall time.
//
//   render_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/image.hpp"
#include "render/mesh_file.hpp"
#include "render/primary_rays.hpp"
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

/// The same rays (PrimaryRays, the renderer's own generator) straight into
/// rtcIntersect16 with the renderer's tiles, packets, footprint culling and
/// MXCSR; no shading, no image.
class BareEmbree {
 public:
  explicit BareEmbree(const TriangleMesh& mesh) {
    device_ = rtcNewDevice(nullptr);
    scene_ = rtcNewScene(device_);
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                           RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                           mesh.vertex_count()));
    auto* ib = static_cast<std::uint32_t*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(std::uint32_t), mesh.triangle_count()));
    std::memcpy(vb, mesh.positions.data(), mesh.positions.size() * sizeof(float));
    std::memcpy(ib, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_MEDIUM);
    rtcCommitScene(scene_);
    if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) throw std::runtime_error("embree");
    const Box box = mesh_bounds(mesh);
    lo_[0] = box.lo.x, lo_[1] = box.lo.y, lo_[2] = box.lo.z;
    hi_[0] = box.hi.x, hi_[1] = box.hi.y, hi_[2] = box.hi.z;
  }
  ~BareEmbree() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }

  /// Returns the number of rays that hit.
  std::size_t trace(const View& view, int width, int height) const {
    const PrimaryRays rays(view.camera, width, height);
    const PrimaryRays::Rect footprint = rays.footprint(lo_, hi_);
    const int tiles_x = (width + 15) / 16, tiles_y = (height + 15) / 16;
    std::atomic<std::size_t> hits{0};
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y), [&](const auto& range) {
      const unsigned csr = _mm_getcsr();
      _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
      _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      alignas(64) RTCRayHit16 rh;
      alignas(64) int valid[16];
      std::size_t local = 0;
      for (int tile = range.begin(); tile != range.end(); ++tile) {
        const int tx0 = (tile % tiles_x) * 16, ty0 = (tile / tiles_x) * 16;
        const int tx1 = std::min(tx0 + 16, width), ty1 = std::min(ty0 + 16, height);
        if (!footprint.overlaps(tx0, ty0, tx1, ty1)) continue;
        for (int py = ty0; py < ty1; py += 4) {
          for (int px = tx0; px < tx1; px += 4) {
            if (!footprint.overlaps(px, py, px + 4, py + 4)) continue;
            rays.packet(px, py, tx1, ty1, rh, valid);
            rtcIntersect16(valid, scene_, &context, &rh);
            for (int l = 0; l < 16; ++l)
              local += valid[l] && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
          }
        }
      }
      hits += local;
      _mm_setcsr(csr);
    });
    return hits;
  }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  float lo_[3] = {}, hi_[3] = {};
};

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
