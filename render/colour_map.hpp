#pragma once
/// @brief ScalarColouring: how a static image maps the vertex scalar to colour.
///
/// The maps are the published perceptual ones, as 256-entry tables
/// (render/colour_maps/make_tables.py names the sources): viridis (the
/// default), inferno and cividis, whose lightness rises monotonically so they
/// read in grey and for most colour-blind viewers too; Moreland's cool-warm
/// diverging map for a scalar with a meaningful midpoint; and greyscale. The
/// range is the caller's and must be global, the same on every rank, or the
/// same scalar would look different in different sub-images.
#include <array>
#include <string>
#include <string_view>

namespace cinesched {

enum class ColourMap { viridis, inferno, cividis, cool_warm, greyscale };

/// Parses "viridis", "inferno", "cividis", "cool-warm" or "greyscale"; throws
/// std::invalid_argument naming the allowed values otherwise.
ColourMap parse_colour_map(std::string_view text);
std::string_view to_string(ColourMap map);
/// The names parse_colour_map accepts, comma-separated.
std::string colour_map_names();

struct ScalarColouring {
  bool enabled = false;  // false: one base colour, as without scalars
  float lo = 0.0f;       // scalar shown as the map's first colour
  float hi = 1.0f;       // ... and its last; values outside are clamped
  ColourMap map = ColourMap::viridis;
};

/// Entries of every map's table.
inline constexpr int kColourMapEntries = 256;

/// `map`'s table: kColourMapEntries sRGB colours in [0, 1], lowest first.
const std::array<float, 3>* colour_table(ColourMap map);

/// The table entry `t` in [0, 1] selects (clamped; NaN gives the first), as
/// matplotlib indexes its own tables: entry min(floor(t * 256), 255).
inline int colour_index(float t) {
  const float x = t * float(kColourMapEntries);
  // Written so that NaN fails both tests and lands on entry 0.
  return x >= float(kColourMapEntries - 1) ? kColourMapEntries - 1 : x > 0.0f ? int(x) : 0;
}

/// `map`'s colour at `t` in [0, 1].
inline std::array<float, 3> colour_at(ColourMap map, float t) {
  return colour_table(map)[colour_index(t)];
}

}  // namespace cinesched
