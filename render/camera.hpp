#pragma once
/// @brief Camera and the paper's camera sets (cinema, inverse-cinema, surface).
#include <string_view>
#include <vector>

#include <cinesched/render/geometry.hpp>

namespace cinesched {

struct Camera {
  Vec3 position;
  Vec3 direction;  // unit view direction
  Vec3 up;         // unit, orthogonal to direction
  float fov_y_degrees = 45.0f;
  /// > 0: the field of view across the image's shorter side, which then
  /// replaces fov_y_degrees for the aspect of the image rendered (see
  /// field_of_view_y): one camera frames an image of any size alike.
  float fov_short_side_degrees = 0.0f;
};

/// The vertical field of view, in degrees, `camera` has in an image
/// `width` x `height`.
float field_of_view_y(const Camera& camera, int width, int height);

/// One image to render: its camera and the Cinema parameters it is listed by.
struct View {
  Camera camera;
  float phi = 0;    // degrees, azimuth
  float theta = 0;  // degrees, polar angle from +z
};

enum class CameraSetKind { cinema, inverse_cinema, surface };

/// Parses "cinema", "inverse-cinema" or "surface"; throws std::invalid_argument
/// naming the allowed values otherwise.
CameraSetKind parse_camera_set(std::string_view text);
std::string_view to_string(CameraSetKind kind);

/// `count` views of `domain`, along a Fibonacci spiral of directions, for
/// images of any size: cinema and surface cameras sit outside the domain's
/// bounding sphere and frame it whole with a margin across the image's
/// shorter side (the surface set narrowed beyond 10 views, paper §4.2.2), so
/// nothing of the domain is cut at any aspect ratio; inverse-cinema cameras
/// look out from the centre. Up is the direction of decreasing theta on the
/// view sphere, which has no jump near the poles.
std::vector<View> make_views(CameraSetKind kind, int count, const Box& domain);

/// The same views with fov_y_degrees set for `width` x `height` images
/// (and fov_short_side_degrees 0): the same images at that size.
std::vector<View> make_views(CameraSetKind kind, int count, const Box& domain, int width,
                             int height);

}  // namespace cinesched
