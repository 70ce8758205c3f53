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
    half_w_ = double(tan_half) * aspect;
    half_h_ = tan_half;
    for (int x = 0; x < width; ++x) {
      sx_[x] = (2.0f * (x + 0.5f) / width - 1.0f) * tan_half * aspect;
    }
    for (int y = 0; y < height; ++y) sy_[y] = (1.0f - 2.0f * (y + 0.5f) / height) * tan_half;
  }

  /// Pixels [x0, x1) x [y0, y1).
  struct Rect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool overlaps(int ax0, int ay0, int ax1, int ay1) const {
      return ax0 < x1 && x0 < ax1 && ay0 < y1 && y0 < ay1;
    }
  };

  /// The pixels outside which no ray can hit anything inside the box
  /// [lo, hi]: its corners projected, widened by two pixels against the
  /// rounding of the rays' own arithmetic; the whole image when a corner is
  /// not in front of the eye (the projection of such a box is unbounded).
  Rect footprint(const float lo[3], const float hi[3]) const {
    const Rect whole{0, 0, int(sx_.size()), int(sy_.size())};
    double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
    for (int corner = 0; corner < 8; ++corner) {
      const double d[3] = {double((corner & 1) ? hi[0] : lo[0]) - eye_.x,
                           double((corner & 2) ? hi[1] : lo[1]) - eye_.y,
                           double((corner & 4) ? hi[2] : lo[2]) - eye_.z};
      const double z = d[0] * fwd_.x + d[1] * fwd_.y + d[2] * fwd_.z;
      const double length = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(z > 1e-3 * length)) return whole;
      const double a = (d[0] * right_.x + d[1] * right_.y + d[2] * right_.z) / z;
      const double b = (d[0] * up_.x + d[1] * up_.y + d[2] * up_.z) / z;
      // Inverse of sx_ and sy_: pixel centre x + 0.5 maps to offset a.
      const double x = (a / half_w_ + 1.0) * 0.5 * double(sx_.size()) - 0.5;
      const double y = (1.0 - b / half_h_) * 0.5 * double(sy_.size()) - 0.5;
      min_x = std::min(min_x, x), max_x = std::max(max_x, x);
      min_y = std::min(min_y, y), max_y = std::max(max_y, y);
    }
    auto clamp = [](double v, int n) { return int(std::clamp(v, 0.0, double(n))); };
    return {clamp(std::floor(min_x) - 2, whole.x1), clamp(std::floor(min_y) - 2, whole.y1),
            clamp(std::ceil(max_x) + 3, whole.x1), clamp(std::ceil(max_y) + 3, whole.y1)};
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
  double half_w_ = 1, half_h_ = 1;  // image-plane half extents at unit distance
  std::vector<float> sx_, sy_;
};

}  // namespace cinesched
