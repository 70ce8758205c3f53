#pragma once
/// @brief ScalarColouring: how a static image maps the vertex scalar to colour.
///
/// The map is a fixed ramp from dark blue through teal and green to yellow,
/// close to matplotlib's viridis (9 points, interpolated linearly): its
/// lightness rises monotonically, so it reads in grey too. The range is the caller's and must be
/// global, the same on every rank and step, or the same scalar would look different in different
/// sub-images.
#include <array>

namespace cinesched {

struct ScalarColouring {
  bool enabled = false;  // false: one base colour, as without scalars
  float lo = 0.0f;       // scalar shown as the ramp's first colour
  float hi = 1.0f;       // ... and its last; values outside are clamped
};

/// The ramp's colour (linear RGB in [0, 1]) at `t`, clamped to [0, 1].
std::array<float, 3> colour_ramp(float t);

}  // namespace cinesched
