#pragma once
/// @brief recolour: a static image from an explorable one, as the renderer would colour it.
#include <array>
#include <optional>

#include "render/colour_map.hpp"
#include "render/image.hpp"

namespace cinesched {

/// The static image of `explorable` (depth, scalar, normal): each hit pixel
/// the colour of its scalar under `colouring` (or the flat base colour if it
/// is disabled), shaded as the renderer shades, with a headlight along the
/// view axis `view_direction` (unit; the direction the camera looks) where
/// the renderer takes each pixel's own ray: within the field of view's cosine
/// of it. Background stays background. Depth is copied.
Image recolour(const Image& explorable, const ScalarColouring& colouring,
               const std::array<float, 3>& view_direction);

/// The least and greatest scalar of `explorable`'s hit pixels, or none if
/// it has none.
std::optional<std::array<float, 2>> scalar_range(const Image& explorable);

/// The unit direction a camera at polar angle `theta` and azimuth `phi`
/// (degrees, as data.csv names them) looks in when it faces the domain's centre.
std::array<float, 3> view_direction(float phi, float theta);

}  // namespace cinesched
