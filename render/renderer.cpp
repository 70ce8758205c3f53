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

/// How render() paints a hit: the payload words it writes, from the
/// triangle's own vertices and the ray only, so that the same triangle looks
/// the same whichever rank holds it. Normals are turned to face the viewer
/// (two-sided surfaces), which also makes the colour independent of winding.
struct Paint {
  bool explorable = false;
  bool by_scalar = false;  // static images: colour by the scalar
  float lo = 0, scale = 0;
  const std::array<float, 3>* table = nullptr;
  const float* corners = nullptr;  // the three vertex scalars of each triangle
};

inline float scalar_at(const float* cs, float u, float v) {
  return (1.0f - u - v) * cs[0] + u * cs[1] + v * cs[2];
}

/// A static image's brightness of a hit with geometric normal n on a ray along d.
inline float shade_of(float nx, float ny, float nz, float dx, float dy, float dz) {
  const float inv = 1.0f / std::sqrt(nx * nx + ny * ny + nz * nz);
  return shading::shade((nx * dx + ny * dy + nz * dz) * inv);
}

inline std::uint32_t base_rgba(float shade) {
  return pack_rgba(kBase[0] * shade, kBase[1] * shade, kBase[2] * shade);
}

inline std::uint32_t scalar_rgba(const Paint& p, float s, float shade) {
  const std::array<float, 3>& c = p.table[colour_index((s - p.lo) * p.scale)];
  return pack_rgba(c[0] * shade, c[1] * shade, c[2] * shade);
}

/// The octahedral encoding of n turned towards the viewer (encode_octahedral
/// spelled out: GCC 12 does not vectorise through its struct return). It is
/// scale-invariant: n needs no normalising.
inline void facing_octahedral(float nx, float ny, float nz, float dx, float dy, float dz, float& eu,
                              float& ev) {
  const float flip = nx * dx + ny * dy + nz * dz > 0.0f ? -1.0f : 1.0f;
  const float x = nx * flip, y = ny * flip, z = nz * flip;
  const float l1 = std::abs(x) + std::abs(y) + std::abs(z);
  const float ou = x / l1, ov = y / l1;
  const float fu = (1.0f - std::abs(ov)) * (ou < 0.0f ? -1.0f : 1.0f);
  const float fv = (1.0f - std::abs(ou)) * (ov < 0.0f ? -1.0f : 1.0f);
  eu = z < 0.0f ? fu : ou;
  ev = z < 0.0f ? fv : ov;
}

/// One hit as the filter sees it.
struct Hit {
  unsigned prim = 0;
  float u = 0, v = 0, nx = 0, ny = 0, nz = 0;
};

/// The payload words of `hit` on a ray along d, as the lane loops of
/// trace() write them (static images: one word; explorable: three).
std::array<std::uint32_t, 3> words_of(const Paint& p, const Hit& hit, float dx, float dy,
                                      float dz) {
  const float* cs = p.corners + 3 * std::size_t(hit.prim);
  if (!p.explorable) {
    const float shade = shade_of(hit.nx, hit.ny, hit.nz, dx, dy, dz);
    return {p.by_scalar ? scalar_rgba(p, scalar_at(cs, hit.u, hit.v), shade) : base_rgba(shade), 0u,
            0u};
  }
  float eu = 0, ev = 0;
  facing_octahedral(hit.nx, hit.ny, hit.nz, dx, dy, dz, eu, ev);
  return {std::bit_cast<std::uint32_t>(scalar_at(cs, hit.u, hit.v)),
          std::bit_cast<std::uint32_t>(eu), std::bit_cast<std::uint32_t>(ev)};
}

/// The intersect context of a packet: Embree's, followed by what the filter
/// keeps per lane (ray id): the nearest fragment accepted so far.
struct NearestContext {
  RTCIntersectContext embree;  // first: Embree reads only this part
  const Paint* paint = nullptr;
  float t[16];
  Hit hit[16];
};

/// Makes a ray's hit the smallest (depth, payload words) of all the hits
/// along it, whatever order the BVH finds them in: the same total order the
/// composite applies across ranks (composite/pixel_kernels.hpp), so the
/// nearest fragment of the whole scene does not depend on how the triangles
/// are split over ranks or over BVH leaves. Otherwise two triangles that
/// share an edge a ray meets (equal depth) would be decided by traversal
/// order, which changes with the BVH, hence with the rank count.
void nearest_fragment_filter(const RTCFilterFunctionNArguments* args) {
  // The context is this trace's own NearestContext (const only in Embree's signature).
  auto* near = reinterpret_cast<NearestContext*>(const_cast<RTCIntersectContext*>(args->context));
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const unsigned lane = RTCRayN_id(args->ray, args->N, i);
    const float t = RTCRayN_tfar(args->ray, args->N, i);  // the candidate's distance
    const Hit hit{RTCHitN_primID(args->hit, args->N, i), RTCHitN_u(args->hit, args->N, i),
                  RTCHitN_v(args->hit, args->N, i),      RTCHitN_Ng_x(args->hit, args->N, i),
                  RTCHitN_Ng_y(args->hit, args->N, i),   RTCHitN_Ng_z(args->hit, args->N, i)};
    bool nearer = t < near->t[lane];
    if (!nearer && t == near->t[lane]) {
      const float dx = RTCRayN_dir_x(args->ray, args->N, i),
                  dy = RTCRayN_dir_y(args->ray, args->N, i),
                  dz = RTCRayN_dir_z(args->ray, args->N, i);
      nearer = words_of(*near->paint, hit, dx, dy, dz) <
               words_of(*near->paint, near->hit[lane], dx, dy, dz);
    }
    if (!nearer) {
      args->valid[i] = 0;
      continue;
    }
    near->t[lane] = t;
    near->hit[lane] = hit;
    // Embree passes on only hits within tfar as it rounds their distance
    // (a reciprocal, not a division): a margin lets every hit as near as
    // this one reach the comparison above. The depth written is near->t.
    RTCRayN_tfar(args->ray, args->N, i) = t + t * 0x1p-16f;
  }
}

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
    rtcSetGeometryIntersectFilterFunction(geom, nearest_fragment_filter);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(impl_->scene, geom);
    rtcReleaseGeometry(geom);
  }
  // Medium quality: the builders that are deterministic across thread counts.
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
  // Robust: the watertight triangle test, whose result for a ray and a
  // triangle is the same in Embree's packet and single-ray traversal. Which
  // of the two a ray gets depends on how many rays of its packet are still
  // active in a BVH node, i.e. on the BVH, hence on the rank count: with the
  // default test a ray through an edge two triangles share can hit one of
  // them in one BVH and neither (a crack) in another.
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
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
  const Paint paint{
      .explorable = explorable,
      .by_scalar = by_scalar,
      .lo = colouring.lo,
      .scale = colouring.hi > colouring.lo ? 1.0f / (colouring.hi - colouring.lo) : 0.0f,
      .table = colour_table(colouring.map),
      .corners = corner_scalars.data()};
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
    NearestContext near;
    rtcInitIntersectContext(&near.embree);
    near.embree.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    near.paint = &paint;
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
          std::fill_n(near.t, 16, std::numeric_limits<float>::infinity());
          if (footprint.overlaps(px, py, px + kPacket, py + kPacket))
            rtcIntersect16(valid, scene, &near.embree, &rh);
          // The payload as words_of() computes it, lane-parallel; a hit's
          // depth is the filter's (Embree's tfar carries its margin).
          if (!explorable) {
#pragma omp simd
            for (int l = 0; l < 16; ++l) {
              const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
              const float shade = shade_of(rh.hit.Ng_x[l], rh.hit.Ng_y[l], rh.hit.Ng_z[l],
                                           rh.ray.dir_x[l], rh.ray.dir_y[l], rh.ray.dir_z[l]);
              lane_depth[l] = hit ? near.t[l] : kBackgroundDepth;
              lane0[l] = hit ? base_rgba(shade) : 0u;
              lane_shade[l] = shade;
            }
            if (by_scalar) {
              // Apart, like the explorable scalar below; misses keep 0.
              for (int l = 0; l < 16; ++l) {
                if (rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
                const float* cs = corners + 3 * std::size_t(rh.hit.primID[l]);
                lane0[l] =
                    scalar_rgba(paint, scalar_at(cs, rh.hit.u[l], rh.hit.v[l]), lane_shade[l]);
              }
            }
          } else {
#pragma omp simd
            for (int l = 0; l < 16; ++l) {
              const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
              float eu = 0, ev = 0;
              facing_octahedral(rh.hit.Ng_x[l], rh.hit.Ng_y[l], rh.hit.Ng_z[l], rh.ray.dir_x[l],
                                rh.ray.dir_y[l], rh.ray.dir_z[l], eu, ev);
              lane_depth[l] = hit ? near.t[l] : kBackgroundDepth;
              lane1[l] = hit ? std::bit_cast<std::uint32_t>(eu) : 0u;
              lane2[l] = hit ? std::bit_cast<std::uint32_t>(ev) : 0u;
            }
            // Apart, so the loop above vectorises without gathers; misses
            // read triangle 0's scalars (primID was preset) and drop them.
            for (int l = 0; l < 16; ++l) {
              const float* cs = corners + 3 * std::size_t(rh.hit.primID[l]);
              const float s = scalar_at(cs, rh.hit.u[l], rh.hit.v[l]);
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
