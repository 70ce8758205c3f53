#pragma once
/// @brief Primary-ray packets of a pinhole camera: the rays Renderer traces (shared with bench/).
///
/// A pixel's ray is a fixed sequence of float operations on per-column and
/// per-row image-plane offsets computed once per view, so pixel (x, y) gets
/// the same ray in every run, on every rank and for any tiling.
#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "render/camera.hpp"

namespace cinesched {

class PrimaryRays {
 public:
  PrimaryRays(const Camera& camera, int width, int height) : sx_(width), sy_(height) {
    eye_ = {camera.position.x, camera.position.y, camera.position.z};
    fwd_ = normalize({camera.direction.x, camera.direction.y, camera.direction.z});
    right_ = normalize(cross(fwd_, {camera.up.x, camera.up.y, camera.up.z}));
    up_ = cross(right_, fwd_);
    const float tan_half = std::tan(camera.fov_y_degrees * 0.5f * 3.14159265358979f / 180.0f);
    const float aspect = float(width) / float(height);
    for (int x = 0; x < width; ++x) {
      sx_[x] = (2.0f * (x + 0.5f) / width - 1.0f) * tan_half * aspect;
    }
    for (int y = 0; y < height; ++y) sy_[y] = (1.0f - 2.0f * (y + 0.5f) / height) * tan_half;
  }

  /// Fills the 4x4 packet whose top-left pixel is (px, py); lanes at or past
  /// x_end or y_end are invalid (valid[l] = 0) but still hold a finite ray.
  /// Hit fields get defined values so shading can run branch-free on misses.
  void packet(int px, int py, int x_end, int y_end, RTCRayHit16& rh, int* valid) const {
    for (int r = 0; r < 4; ++r) {
      const int y = std::min(py + r, y_end - 1);
      const float b = sy_[y];
#pragma omp simd
      for (int c = 0; c < 4; ++c) {
        const int l = 4 * r + c;
        const float a = sx_[std::min(px + c, x_end - 1)];
        valid[l] = ((px + c < x_end) & (py + r < y_end)) ? -1 : 0;
        const float dx = fwd_.x + a * right_.x + b * up_.x;
        const float dy = fwd_.y + a * right_.y + b * up_.y;
        const float dz = fwd_.z + a * right_.z + b * up_.z;
        const float inv = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
        rh.ray.org_x[l] = eye_.x;
        rh.ray.org_y[l] = eye_.y;
        rh.ray.org_z[l] = eye_.z;
        rh.ray.dir_x[l] = dx * inv;
        rh.ray.dir_y[l] = dy * inv;
        rh.ray.dir_z[l] = dz * inv;
        rh.ray.tnear[l] = 0.0f;
        rh.ray.tfar[l] = std::numeric_limits<float>::infinity();
        rh.ray.time[l] = 0.0f;
        rh.ray.mask[l] = ~0u;
        rh.ray.id[l] = unsigned(l);
        rh.ray.flags[l] = 0;
        rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[l] = 0;
        rh.hit.Ng_x[l] = 0.0f;
        rh.hit.Ng_y[l] = 0.0f;
        rh.hit.Ng_z[l] = 1.0f;
        rh.hit.u[l] = 0.0f;
        rh.hit.v[l] = 0.0f;
      }
    }
  }

 private:
  struct F3 {
    float x, y, z;
  };
  static F3 normalize(F3 a) {
    const float s = 1.0f / std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
    return {a.x * s, a.y * s, a.z * s};
  }
  static F3 cross(F3 a, F3 b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
  }

  F3 eye_{}, fwd_{}, right_{}, up_{};
  std::vector<float> sx_, sy_;
};

}  // namespace cinesched
