#pragma once
/// @brief BareEmbree: the renderer's rays straight into Embree, the bound a renderer is held to.
///
/// Shared by bench/render_bench.cpp (synthetic scenes) and bench/bare_rays.cpp
/// (a mesh file's rank blocks, as the CLI splits them).
#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <xmmintrin.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include "render/camera.hpp"
#include "render/geometry.hpp"
#include "render/mesh_file.hpp"
#include "render/primary_rays.hpp"

namespace cinesched {

/// The same rays (PrimaryRays, the renderer's own generator) straight into
/// rtcIntersect16 with the renderer's tiles, packets, footprint culling and
/// MXCSR; no shading, no image.
class BareEmbree {
 public:
  /// Builds the BVH; inside the oneTBB arena that will trace, as the Renderer.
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
  BareEmbree(const BareEmbree&) = delete;
  BareEmbree& operator=(const BareEmbree&) = delete;

  /// Returns the number of rays that hit. Runs in the calling oneTBB arena.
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

}  // namespace cinesched
