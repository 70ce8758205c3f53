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
};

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

/// `count` views of `domain`, along a Fibonacci spiral of directions.
std::vector<View> make_views(CameraSetKind kind, int count, const Box& domain, int width,
                             int height);

}  // namespace cinesched
