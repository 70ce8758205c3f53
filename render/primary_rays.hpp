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
    const float tan_half =
        std::tan(field_of_view_y(camera, width, height) * 0.5f * 3.14159265358979f / 180.0f);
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
  /// [lo, hi], widened by two pixels against the rounding of the rays' own
  /// arithmetic. A ray only goes forward, so only the part of the box in
  /// front of the eye counts: empty if none is (the whole image if a corner
  /// is within rounding of the eye's plane). Where the box crosses the
  /// eye's plane its projection is unbounded towards the side of the eye
  /// each crossing lies on (a pixel's offset is lateral over forward
  /// distance), and unbounded both ways when a crossing is level with the eye.
  Rect footprint(const float lo[3], const float hi[3]) const {
    const Rect whole{0, 0, int(sx_.size()), int(sy_.size())};
    double fz[8], fr[8], fu[8], length[8];
    bool any_in_front = false, on_the_plane = false;
    for (int corner = 0; corner < 8; ++corner) {
      const double d[3] = {double((corner & 1) ? hi[0] : lo[0]) - eye_.x,
                           double((corner & 2) ? hi[1] : lo[1]) - eye_.y,
                           double((corner & 4) ? hi[2] : lo[2]) - eye_.z};
      fz[corner] = d[0] * fwd_.x + d[1] * fwd_.y + d[2] * fwd_.z;
      fr[corner] = d[0] * right_.x + d[1] * right_.y + d[2] * right_.z;
      fu[corner] = d[0] * up_.x + d[1] * up_.y + d[2] * up_.z;
      length[corner] = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      // Within rounding of the eye's plane, a corner's side is not trusted.
      const double margin = 1e-6 * length[corner];
      any_in_front |= fz[corner] > -margin;
      on_the_plane |= std::abs(fz[corner]) <= margin;
    }
    if (!any_in_front) return {};
    if (on_the_plane) return whole;
    // Offsets a = lateral / forward, b likewise upwards, over the corners in
    // front and the limits at the crossings of the eye's plane.
    double min_a = 1e300, max_a = -1e300, min_b = 1e300, max_b = -1e300;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    for (int c = 0; c < 8; ++c) {
      if (fz[c] > 0) {
        min_a = std::min(min_a, fr[c] / fz[c]), max_a = std::max(max_a, fr[c] / fz[c]);
        min_b = std::min(min_b, fu[c] / fz[c]), max_b = std::max(max_b, fu[c] / fz[c]);
      }
      for (int bit : {1, 2, 4}) {
        if (c & bit) continue;
        const int e = c | bit;  // the edge (c, e)
        if ((fz[c] > 0) == (fz[e] > 0)) continue;
        // Where the edge crosses the eye's plane (z = 0), and which side of
        // the eye that is: the offsets grow without bound towards it.
        const double t = fz[c] / (fz[c] - fz[e]);
        const double r = fr[c] + t * (fr[e] - fr[c]), u = fu[c] + t * (fu[e] - fu[c]);
        const double level = 1e-6 * (length[c] + length[e]);
        if (r > -level) max_a = kInf;
        if (r < level) min_a = -kInf;
        if (u > -level) max_b = kInf;
        if (u < level) min_b = -kInf;
      }
    }
    // Inverse of sx_ and sy_: pixel centre x + 0.5 maps to offset a.
    const double n_x = double(sx_.size()), n_y = double(sy_.size());
    auto x_of = [&](double a) { return (a / half_w_ + 1.0) * 0.5 * n_x - 0.5; };
    auto y_of = [&](double b) { return (1.0 - b / half_h_) * 0.5 * n_y - 0.5; };
    auto clamp = [](double v, int n) {
      return std::isnan(v) ? 0 : int(std::clamp(v, 0.0, double(n)));
    };
    return {
        clamp(std::floor(x_of(min_a)) - 2, whole.x1), clamp(std::floor(y_of(max_b)) - 2, whole.y1),
        clamp(std::ceil(x_of(max_a)) + 3, whole.x1), clamp(std::ceil(y_of(min_b)) + 3, whole.y1)};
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
