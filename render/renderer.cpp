#include "render/renderer.hpp"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "render/normal_encoding.hpp"
#include "render/primary_rays.hpp"
#include "render/shading.hpp"

namespace cinesched {

namespace {

constexpr int kTile = 16;   // tile edge in pixels: one parallel_for item
constexpr int kPacket = 4;  // 4x4 pixels per rtcIntersect16 packet
using shading::kBase;
using shading::pack_rgba;

/// One device for the process: creating a device spins up Embree's state and
/// costs milliseconds, while scenes are cheap. It lives until exit on purpose;
/// a static destructor could run after TBB has shut down.
RTCDevice device() {
  static RTCDevice dev = [] {
    RTCDevice d = rtcNewDevice(nullptr);
    if (d == nullptr) {
      throw std::runtime_error("rtcNewDevice failed, Embree error " +
                               std::to_string(int(rtcGetDeviceError(nullptr))));
    }
    return d;
  }();
  return dev;
}

void check(const char* what) {
  const RTCError err = rtcGetDeviceError(device());
  if (err != RTC_ERROR_NONE) {
    throw std::runtime_error(std::string(what) + " failed, Embree error " +
                             std::to_string(int(err)));
  }
}

/// Flush-to-zero and denormals-are-zero for the tile, restoring the caller's
/// MXCSR afterwards: Embree traversal slows down by orders of magnitude on
/// denormals, but the thread that calls render() may be the user's.
class FlushDenormals {
 public:
  FlushDenormals() : saved_(_mm_getcsr()) {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  }
  ~FlushDenormals() { _mm_setcsr(saved_); }
  FlushDenormals(const FlushDenormals&) = delete;
  FlushDenormals& operator=(const FlushDenormals&) = delete;

 private:
  unsigned saved_;
};

}  // namespace

struct Renderer::Impl {
  RTCScene scene = nullptr;
  // The three vertex scalars of each triangle side by side: a hit then reads
  // one cache line instead of an index triple plus three scattered scalars.
  std::vector<float> corner_scalars;
  std::size_t triangles = 0;
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};  // the vertices' bounding box
  bool cull = true;

  /// render()'s tile loop; with kSample, render_sample()'s: no fill, only
  /// the sampled tiles traced, their hits counted.
  template <bool kSample>
  RenderSample trace(const View& view, Image& out, const ScalarColouring& colouring,
                     int stride) const;
};

Renderer::Renderer(const MeshView& mesh) : impl_(std::make_unique<Impl>()) {
  const std::size_t nv = mesh.positions.size() / 3, nt = mesh.indices.size() / 3;
  if (mesh.positions.size() % 3 != 0 || mesh.indices.size() % 3 != 0) {
    throw std::invalid_argument("mesh positions and indices must come in threes");
  }
  if (!mesh.scalars.empty() && mesh.scalars.size() != nv) {
    throw std::invalid_argument("mesh has " + std::to_string(mesh.scalars.size()) +
                                " scalars for " + std::to_string(nv) + " vertices");
  }
  for (std::uint32_t i : mesh.indices) {
    if (i >= nv) {
      throw std::invalid_argument("mesh index " + std::to_string(i) + " >= vertex count " +
                                  std::to_string(nv));
    }
  }
  // Embree's builders assume finite coordinates (a NaN aborts inside them).
  for (std::size_t k = 0; k < mesh.positions.size(); ++k) {
    if (!std::isfinite(mesh.positions[k])) {
      throw std::invalid_argument("mesh vertex " + std::to_string(k / 3) +
                                  " has a coordinate that is not finite");
    }
  }
  impl_->triangles = nt;
  for (int a = 0; a < 3; ++a) {
    impl_->lo[a] = std::numeric_limits<float>::max();
    impl_->hi[a] = std::numeric_limits<float>::lowest();
  }
  for (std::size_t k = 0; k < mesh.positions.size(); ++k) {
    impl_->lo[k % 3] = std::min(impl_->lo[k % 3], mesh.positions[k]);
    impl_->hi[k % 3] = std::max(impl_->hi[k % 3], mesh.positions[k]);
  }
  impl_->corner_scalars.assign(3 * nt, 0.0f);
  if (!mesh.scalars.empty()) {
    for (std::size_t k = 0; k < 3 * nt; ++k)
      impl_->corner_scalars[k] = mesh.scalars[mesh.indices[k]];
  }
  impl_->scene = rtcNewScene(device());
  if (nt > 0) {
    RTCGeometry geom = rtcNewGeometry(device(), RTC_GEOMETRY_TYPE_TRIANGLE);
    // Embree-allocated buffers carry the tail padding its SIMD loads need.
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
    auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), nt));
    check("rtcSetNewGeometryBuffer");
    std::memcpy(vb, mesh.positions.data(), mesh.positions.size() * sizeof(float));
    std::memcpy(ib, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);
  }
  // Medium quality: the builders that are deterministic across thread counts.
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
  rtcCommitScene(impl_->scene);
  check("rtcCommitScene");
}

void Renderer::set_footprint_culling(bool on) { impl_->cull = on; }

Renderer::~Renderer() {
  if (impl_ && impl_->scene) rtcReleaseScene(impl_->scene);
}

void Renderer::render(const View& view, Image& out, const ScalarColouring& colouring) const {
  impl_->trace<false>(view, out, colouring, 1);
}

RenderSample Renderer::render_sample(const View& view, Image& out, int stride) const {
  if (stride != 1 && stride != 2 && stride != 4 && stride != 8 && stride != 16) {
    throw std::invalid_argument("render_sample stride " + std::to_string(stride) +
                                " is not 1, 2, 4, 8 or 16");
  }
  return impl_->trace<true>(view, out, {}, stride);
}

template <bool kSample>
RenderSample Renderer::Impl::trace(const View& view, Image& out, const ScalarColouring& colouring,
                                   int stride) const {
  const int width = out.width(), height = out.height();
  if (width <= 0 || height <= 0) return {};
  const bool explorable = out.type() == ImageType::explorable;
  const bool by_scalar = !explorable && colouring.enabled;
  const float scale = colouring.hi > colouring.lo ? 1.0f / (colouring.hi - colouring.lo) : 0.0f;
  const std::array<float, 3>* table = colour_table(colouring.map);
  const PixelRect before = out.written();  // taking the planes below widens it
  const std::vector<PixelRect> drawn_before(out.drawn().begin(), out.drawn().end());
  const auto clear_before = [&] {
    for (const PixelRect& band : drawn_before) out.clear(band);
  };
  float* depth = out.depth().data();
  std::uint32_t* plane0 = out.plane(0).data();
  std::uint32_t* plane1 = explorable ? out.plane(1).data() : nullptr;
  std::uint32_t* plane2 = explorable ? out.plane(2).data() : nullptr;

  if (triangles == 0) {
    if constexpr (!kSample) {
      clear_before();
      out.background_outside({});
    }
    return {};
  }

  const PrimaryRays rays(view.camera, width, height);
  // Only the rays that can reach this rank's geometry are traced: a rank's
  // block covers a fraction of the frame, and a ray that misses every box
  // still costs Embree a traversal start. The others stay preset misses.
  const PrimaryRays::Rect footprint =
      cull ? rays.footprint(lo, hi) : PrimaryRays::Rect{0, 0, width, height};
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  // Every pixel of a tile the footprint overlaps is written (a miss as
  // background); no other pixel is. What an earlier use of `out` left
  // outside these tiles is cleared here, which an image fresh from reset()
  // never needs.
  const PixelRect traced =
      footprint.x1 <= footprint.x0 || footprint.y1 <= footprint.y0
          ? PixelRect{}
          : PixelRect{std::max(0, footprint.x0) / kTile * kTile,
                      std::max(0, footprint.y0) / kTile * kTile,
                      std::min(width, (footprint.x1 + kTile - 1) / kTile * kTile),
                      std::min(height, (footprint.y1 + kTile - 1) / kTile * kTile)};
  if constexpr (!kSample) {
    if (!traced.contains(before)) clear_before();
  }
  // Per row, the columns [row_x0, row_x1) its hits span: what the image
  // records as drawn (Image::drawn()), so that compositing reads the
  // silhouette's rows, not the footprint's rectangle.
  std::vector<std::atomic<int>> row_x0(kSample ? 0 : height), row_x1(kSample ? 0 : height);
  for (auto& x : row_x0) x.store(width, std::memory_order_relaxed);
  const float* corners = corner_scalars.data();
  std::atomic<std::int64_t> tile_pixels{0}, sampled_pixels{0}, sampled_hits{0};
  // A sample traces whole tiles, one in `stride` on a staggered lattice:
  // within a tile, packets follow each other over the same BVH nodes as in
  // render(). A footprint of fewer than 4 x stride tiles is traced whole.
  int tile_stride = 1;
  if constexpr (kSample) {
    const auto span = [](int first, int end) {  // tiles over pixels [first, end)
      return end > first ? (end + kTile - 1) / kTile - first / kTile : 0;
    };
    const std::int64_t footprint_tiles =
        std::int64_t(span(footprint.x0, footprint.x1)) * span(footprint.y0, footprint.y1);
    if (footprint_tiles >= 4 * std::int64_t(stride)) tile_stride = stride;
  }

  tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y), [&](const auto& range) {
    FlushDenormals ftz;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    // Shaded lanes, copied out a packet row (4 contiguous pixels) at a time.
    alignas(64) float lane_depth[16];
    alignas(64) std::uint32_t lane0[16], lane1[16], lane2[16];
    alignas(64) float lane_shade[16];
    std::int64_t range_tile_pixels = 0, range_sampled_pixels = 0, range_hits = 0;
    int tile_x0[kTile], tile_x1[kTile];  // a tile's rows' hit columns, as row_x0/row_x1
    for (int tile = range.begin(); tile != range.end(); ++tile) {
      const int tx0 = (tile % tiles_x) * kTile, ty0 = (tile / tiles_x) * kTile;
      const int tx1 = std::min(tx0 + kTile, width), ty1 = std::min(ty0 + kTile, height);
      if (!footprint.overlaps(tx0, ty0, tx1, ty1)) continue;  // background already
      if constexpr (kSample) {
        const std::int64_t pixels = std::int64_t(tx1 - tx0) * (ty1 - ty0);
        range_tile_pixels += pixels;
        if ((tile % tiles_x + 3 * (tile / tiles_x)) % tile_stride != 0) continue;
        range_sampled_pixels += pixels;
      }
      // Ask for the tile's image lines now: their read-for-ownership misses
      // then overlap the tracing instead of stalling the stores (explorable
      // images are 16 bytes a pixel; this alone was ~15 % of render time).
      for (int y = ty0; y < ty1; ++y) {
        const std::size_t first = std::size_t(y) * width + tx0, last = first + (tx1 - tx0 - 1);
        for (void* plane : {static_cast<void*>(depth), static_cast<void*>(plane0),
                            static_cast<void*>(plane1), static_cast<void*>(plane2)}) {
          if (plane == nullptr) continue;
          __builtin_prefetch(static_cast<float*>(plane) + first, 1, 3);
          __builtin_prefetch(static_cast<float*>(plane) + last, 1, 3);
        }
      }
      std::fill_n(tile_x0, kTile, width);
      std::fill_n(tile_x1, kTile, 0);
      for (int py = ty0; py < ty1; py += kPacket) {
        for (int px = tx0; px < tx1; px += kPacket) {
          rays.packet(px, py, tx1, ty1, rh, valid);
          if (footprint.overlaps(px, py, px + kPacket, py + kPacket))
            rtcIntersect16(valid, scene, &context, &rh);
          // Colour, normal and scalar come from the triangle's own vertices
          // and the ray only, so the same triangle looks the same whichever
          // rank holds it. Normals are turned to face the viewer (two-sided
          // surfaces), which also makes the colour independent of winding.
          if (!explorable) {
#pragma omp simd
            for (int l = 0; l < 16; ++l) {
              const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
              const float nx = rh.hit.Ng_x[l], ny = rh.hit.Ng_y[l], nz = rh.hit.Ng_z[l];
              const float inv = 1.0f / std::sqrt(nx * nx + ny * ny + nz * nz);
              const float facing =
                  (nx * rh.ray.dir_x[l] + ny * rh.ray.dir_y[l] + nz * rh.ray.dir_z[l]) * inv;
              const float shade = shading::shade(facing);
              const std::uint32_t rgba =
                  pack_rgba(kBase[0] * shade, kBase[1] * shade, kBase[2] * shade);
              lane_depth[l] = hit ? rh.ray.tfar[l] : kBackgroundDepth;
              lane0[l] = hit ? rgba : 0u;
              lane_shade[l] = shade;
            }
            if (by_scalar) {
              // Apart, like the explorable scalar below; misses keep 0.
              for (int l = 0; l < 16; ++l) {
                if (rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
                const float* cs = corners + 3 * std::size_t(rh.hit.primID[l]);
                const float u = rh.hit.u[l], v = rh.hit.v[l];
                const float s = (1.0f - u - v) * cs[0] + u * cs[1] + v * cs[2];
                const std::array<float, 3>& c = table[colour_index((s - colouring.lo) * scale)];
                lane0[l] =
                    pack_rgba(c[0] * lane_shade[l], c[1] * lane_shade[l], c[2] * lane_shade[l]);
              }
            }
          } else {
            // The octahedral encoding is scale-invariant: Ng needs no
            // normalising, only turning towards the viewer.
#pragma omp simd
            for (int l = 0; l < 16; ++l) {
              const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
              const float nx = rh.hit.Ng_x[l], ny = rh.hit.Ng_y[l], nz = rh.hit.Ng_z[l];
              const float facing =
                  nx * rh.ray.dir_x[l] + ny * rh.ray.dir_y[l] + nz * rh.ray.dir_z[l];
              const float flip = facing > 0.0f ? -1.0f : 1.0f;
              // encode_octahedral spelled out: GCC 12 does not vectorise
              // through its struct return.
              const float x = nx * flip, y = ny * flip, z = nz * flip;
              const float l1 = std::abs(x) + std::abs(y) + std::abs(z);
              const float ou = x / l1, ov = y / l1;
              const float fu = (1.0f - std::abs(ov)) * (ou < 0.0f ? -1.0f : 1.0f);
              const float fv = (1.0f - std::abs(ou)) * (ov < 0.0f ? -1.0f : 1.0f);
              const float eu = z < 0.0f ? fu : ou, ev = z < 0.0f ? fv : ov;
              lane_depth[l] = hit ? rh.ray.tfar[l] : kBackgroundDepth;
              lane1[l] = hit ? std::bit_cast<std::uint32_t>(eu) : 0u;
              lane2[l] = hit ? std::bit_cast<std::uint32_t>(ev) : 0u;
            }
            // Apart, so the loop above vectorises without gathers; misses
            // read triangle 0's scalars (primID was preset) and drop them.
            for (int l = 0; l < 16; ++l) {
              const float* cs = corners + 3 * std::size_t(rh.hit.primID[l]);
              const float u = rh.hit.u[l], v = rh.hit.v[l];
              const float s = (1.0f - u - v) * cs[0] + u * cs[1] + v * cs[2];
              lane0[l] = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID
                             ? std::bit_cast<std::uint32_t>(s)
                             : 0u;
            }
          }
          if constexpr (kSample) {
            for (int l = 0; l < 16; ++l)
              range_hits += valid[l] != 0 && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
          }
          if constexpr (!kSample) {
            for (int row = 0; row < kPacket && py + row < ty1; ++row) {
              for (int col = 0; col < kPacket && px + col < tx1; ++col) {
                if (lane_depth[kPacket * row + col] == kBackgroundDepth) continue;
                tile_x0[py + row - ty0] = std::min(tile_x0[py + row - ty0], px + col);
                tile_x1[py + row - ty0] = std::max(tile_x1[py + row - ty0], px + col + 1);
              }
            }
          }
          if (px + kPacket <= tx1 && py + kPacket <= ty1) {
            // Whole packet: constant-size copies the compiler turns into moves.
            for (int row = 0; row < kPacket; ++row) {
              const std::size_t p = std::size_t(py + row) * width + px;
              std::memcpy(depth + p, lane_depth + 4 * row, 16);
              std::memcpy(plane0 + p, lane0 + 4 * row, 16);
              if (explorable) {
                std::memcpy(plane1 + p, lane1 + 4 * row, 16);
                std::memcpy(plane2 + p, lane2 + 4 * row, 16);
              }
            }
          } else {
            const std::size_t bytes = std::size_t(std::min(kPacket, tx1 - px)) * 4;
            for (int row = 0; row < kPacket && py + row < ty1; ++row) {
              const std::size_t p = std::size_t(py + row) * width + px;
              std::memcpy(depth + p, lane_depth + 4 * row, bytes);
              std::memcpy(plane0 + p, lane0 + 4 * row, bytes);
              if (explorable) {
                std::memcpy(plane1 + p, lane1 + 4 * row, bytes);
                std::memcpy(plane2 + p, lane2 + 4 * row, bytes);
              }
            }
          }
        }
      }
      if constexpr (!kSample) {
        for (int y = ty0; y < ty1; ++y) {
          if (tile_x1[y - ty0] == 0) continue;
          int seen = row_x0[y].load(std::memory_order_relaxed);
          while (
              tile_x0[y - ty0] < seen &&
              !row_x0[y].compare_exchange_weak(seen, tile_x0[y - ty0], std::memory_order_relaxed)) {
          }
          seen = row_x1[y].load(std::memory_order_relaxed);
          while (
              tile_x1[y - ty0] > seen &&
              !row_x1[y].compare_exchange_weak(seen, tile_x1[y - ty0], std::memory_order_relaxed)) {
          }
        }
      }
    }
    if constexpr (kSample) {
      tile_pixels += range_tile_pixels;
      sampled_pixels += range_sampled_pixels;
      sampled_hits += range_hits;
    }
  });
  if constexpr (!kSample) {
    std::vector<int> x0(height), x1(height);
    for (int y = 0; y < height; ++y) {
      x0[y] = row_x0[y].load(std::memory_order_relaxed);
      x1[y] = row_x1[y].load(std::memory_order_relaxed);
    }
    out.background_outside(traced, bands_of_rows(x0, x1));
  }
  const auto [first, last] = traced.span(width);
  return {tile_pixels, sampled_pixels, sampled_hits, std::int64_t(last - first),
          std::int64_t(first)};
}

}  // namespace cinesched
