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
// Camera distance from the centre in bounding-sphere radii: a field of view
// near the usual 40-45 degrees, where perspective barely distorts the domain.
constexpr double kCinemaDistance = 3.0;
// The bounding sphere's silhouette fills this share of the shorter side:
// a rim of background around the whole domain.
constexpr double kSphereFill = 1.0 / 1.08;

struct D3 {
  double x, y, z;
};
D3 sub(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
double dot(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
D3 scale(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
Vec3 to_vec(D3 a) { return {float(a.x), float(a.y), float(a.z)}; }

double degrees(double radians) { return radians * 180.0 / kPi; }
double radians(double degrees) { return degrees * kPi / 180.0; }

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

float field_of_view_y(const Camera& camera, int width, int height) {
  if (!(camera.fov_short_side_degrees > 0)) return camera.fov_y_degrees;
  if (width <= height) {
    // The short side is horizontal: widen vertically by the aspect.
    const double tan_half = std::tan(radians(0.5 * camera.fov_short_side_degrees));
    return float(2.0 * degrees(std::atan(tan_half * double(height) / width)));
  }
  return camera.fov_short_side_degrees;
}

std::vector<View> make_views(CameraSetKind kind, int count, const Box& domain) {
  if (count < 1) throw std::invalid_argument("view count must be >= 1");
  const D3 centre{0.5 * (double(domain.lo.x) + domain.hi.x),
                  0.5 * (double(domain.lo.y) + domain.hi.y),
                  0.5 * (double(domain.lo.z) + domain.hi.z)};
  const D3 half = sub(D3{domain.hi.x, domain.hi.y, domain.hi.z}, centre);
  const double radius = std::sqrt(dot(half, half));
  const double golden_angle = kPi * (3.0 - std::sqrt(5.0));
  // The sphere seen from kCinemaDistance radii subtends asin(1 / distance)
  // either side of the centre, whatever the domain's orientation.
  double fov = 2.0 * degrees(std::atan(std::tan(std::asin(1.0 / kCinemaDistance)) / kSphereFill));
  if (kind == CameraSetKind::surface && count > kSurfaceReferenceViews)
    fov *= double(kSurfaceReferenceViews) / count;

  std::vector<View> views;
  views.reserve(count);
  for (int i = 0; i < count; ++i) {
    // Fibonacci spiral: equal-area bands in z, golden-angle steps in azimuth,
    // so any count covers the sphere evenly without crowding the poles.
    const double z = 1.0 - (2.0 * i + 1.0) / count;
    const double rxy = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double azimuth = std::fmod(golden_angle * i, 2.0 * kPi);
    const double polar = std::acos(z);
    const D3 out{rxy * std::cos(azimuth), rxy * std::sin(azimuth), z};
    // Towards decreasing theta along the meridian: unit and orthogonal to
    // `out` for every direction, poles included, and turning only with phi.
    const D3 up{-std::cos(polar) * std::cos(azimuth), -std::cos(polar) * std::sin(azimuth),
                std::sin(polar)};

    View view;
    view.phi = float(degrees(azimuth));
    view.theta = float(degrees(polar));
    view.camera.up = to_vec(up);
    if (kind == CameraSetKind::inverse_cinema) {
      view.camera.position = to_vec(centre);
      view.camera.direction = to_vec(out);
      view.camera.fov_y_degrees = kInverseCinemaFovDegrees;
      view.camera.fov_short_side_degrees = kInverseCinemaFovDegrees;
    } else {
      const double d = kCinemaDistance * radius;
      view.camera.position =
          to_vec({centre.x + out.x * d, centre.y + out.y * d, centre.z + out.z * d});
      view.camera.direction = to_vec(scale(out, -1.0));
      view.camera.fov_y_degrees = float(fov);
      view.camera.fov_short_side_degrees = float(fov);
    }
    views.push_back(view);
  }
  return views;
}

std::vector<View> make_views(CameraSetKind kind, int count, const Box& domain, int width,
                             int height) {
  if (width < 1 || height < 1) throw std::invalid_argument("image size must be >= 1x1");
  std::vector<View> views = make_views(kind, count, domain);
  for (View& v : views) {
    v.camera.fov_y_degrees = field_of_view_y(v.camera, width, height);
    v.camera.fov_short_side_degrees = 0.0f;
  }
  return views;
}

}  // namespace cinesched
