#include "render/camera.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cinesched {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Views beyond this count shrink the surface set's field of view in proportion
// (paper §4.2.2); at this count it equals the cinema field of view.
constexpr int kSurfaceReferenceViews = 10;
constexpr float kInverseCinemaFovDegrees = 60.0f;
// Camera distance from the centre in bounding-sphere radii. Far enough that
// perspective barely widens the silhouette, near enough that the fitted field
// of view stays well above float trouble.
constexpr double kCinemaDistance = 2.0;

struct D3 {
  double x, y, z;
};
D3 sub(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double dot(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
D3 cross(D3 a, D3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
D3 scale(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
D3 normalize(D3 a) { return scale(a, 1.0 / std::sqrt(dot(a, a))); }
Vec3 to_vec(D3 a) { return {float(a.x), float(a.y), float(a.z)}; }

/// An up vector orthogonal to `dir`: world +z projected, or +y near the poles
/// where +z is nearly parallel.
D3 up_for(D3 dir) {
  const D3 world = std::abs(dir.z) > 0.999 ? D3{0, 1, 0} : D3{0, 0, 1};
  return normalize(sub(world, scale(dir, dot(world, dir))));
}

struct Aim {
  D3 dir, up;
  double fov_degrees;
};

/// Turns a camera at `eye` from `dir` (towards the box centre) so the box's
/// projection is centred in the image, then takes the vertical field of view
/// that just contains the eight corners: the image edges touch the projected
/// box on one axis, the least background a pinhole camera at `eye` can have.
/// Perspective makes the projection of a centred box lopsided, which a
/// symmetric fit around the centre would pay for in empty rows.
Aim fit_box(const Box& box, D3 eye, D3 dir, double aspect) {
  D3 up = up_for(dir);
  double tan_half = 0;
  for (int iteration = 0; iteration < 8; ++iteration) {
    const D3 right = cross(dir, up);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (int c = 0; c < 8; ++c) {
      const D3 p{(c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y,
                 (c & 4) ? box.hi.z : box.lo.z};
      const D3 r = sub(p, eye);
      const double depth = dot(r, dir);
      x0 = std::min(x0, dot(r, right) / depth), x1 = std::max(x1, dot(r, right) / depth);
      y0 = std::min(y0, dot(r, up) / depth), y1 = std::max(y1, dot(r, up) / depth);
    }
    tan_half = std::max({-y0, y1, -x0 / aspect, x1 / aspect});
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    if (std::abs(cx) + std::abs(cy) < 1e-7 * tan_half) break;
    dir = normalize({dir.x + cx * right.x + cy * up.x, dir.y + cx * right.y + cy * up.y,
                     dir.z + cx * right.z + cy * up.z});
    up = up_for(dir);
  }
  return {dir, up, 2.0 * std::atan(tan_half) * 180.0 / kPi};
}

}  // namespace

CameraSetKind parse_camera_set(std::string_view text) {
  if (text == "cinema") return CameraSetKind::cinema;
  if (text == "inverse-cinema") return CameraSetKind::inverse_cinema;
  if (text == "surface") return CameraSetKind::surface;
  throw std::invalid_argument("unknown camera set '" + std::string(text) +
                              "'; allowed: cinema, inverse-cinema, surface");
}

std::string_view to_string(CameraSetKind kind) {
  switch (kind) {
    case CameraSetKind::cinema:
      return "cinema";
    case CameraSetKind::inverse_cinema:
      return "inverse-cinema";
    case CameraSetKind::surface:
      return "surface";
  }
  return "unknown";
}

std::vector<View> make_views(CameraSetKind kind, int count, const Box& domain, int width,
                             int height) {
  if (count < 1) throw std::invalid_argument("view count must be >= 1");
  if (width < 1 || height < 1) throw std::invalid_argument("image size must be >= 1x1");
  const D3 centre{0.5 * (double(domain.lo.x) + domain.hi.x),
                  0.5 * (double(domain.lo.y) + domain.hi.y),
                  0.5 * (double(domain.lo.z) + domain.hi.z)};
  const D3 half = sub(D3{domain.hi.x, domain.hi.y, domain.hi.z}, centre);
  const double radius = std::sqrt(dot(half, half));
  const double aspect = double(width) / height;
  const double golden_angle = kPi * (3.0 - std::sqrt(5.0));

  std::vector<View> views;
  views.reserve(count);
  for (int i = 0; i < count; ++i) {
    // Fibonacci spiral: equal-area bands in z, golden-angle steps in azimuth,
    // so any count covers the sphere evenly without crowding the poles.
    const double z = 1.0 - (2.0 * i + 1.0) / count;
    const double rxy = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double azimuth = std::fmod(golden_angle * i, 2.0 * kPi);
    const D3 out{rxy * std::cos(azimuth), rxy * std::sin(azimuth), z};

    View view;
    view.phi = float(azimuth * 180.0 / kPi);
    view.theta = float(std::acos(z) * 180.0 / kPi);
    if (kind == CameraSetKind::inverse_cinema) {
      view.camera.position = to_vec(centre);
      view.camera.direction = to_vec(out);
      view.camera.up = to_vec(up_for(out));
      view.camera.fov_y_degrees = kInverseCinemaFovDegrees;
    } else {
      const D3 eye{centre.x + out.x * kCinemaDistance * radius,
                   centre.y + out.y * kCinemaDistance * radius,
                   centre.z + out.z * kCinemaDistance * radius};
      const Aim aim = fit_box(domain, eye, scale(out, -1.0), aspect);
      double fov = aim.fov_degrees;
      if (kind == CameraSetKind::surface && count > kSurfaceReferenceViews) {
        fov *= double(kSurfaceReferenceViews) / count;
      }
      view.camera.position = to_vec(eye);
      view.camera.direction = to_vec(aim.dir);
      view.camera.up = to_vec(aim.up);
      view.camera.fov_y_degrees = float(fov);
    }
    views.push_back(view);
  }
  return views;
}

}  // namespace cinesched
