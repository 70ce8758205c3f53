#pragma once
/// @brief How static images are shaded: Lambert with a headlight, in one place
/// for the renderer and for recolouring explorable images (render/recolour.hpp).
#include <algorithm>
#include <cstdint>

namespace cinesched::shading {

inline constexpr float kAmbient = 0.15f;
inline constexpr float kDiffuse = 0.85f;
/// The one colour of a flat image (sRGB).
inline constexpr float kBase[3] = {0.90f, 0.72f, 0.45f};

/// The brightness of a surface whose unit normal makes cosine `facing` with
/// the ray (either side: surfaces are two-sided).
inline float shade(float facing) { return kAmbient + kDiffuse * std::abs(facing); }

/// Colour channels in [0, 1] to RGBA8, R in the low byte, opaque.
inline std::uint32_t pack_rgba(float r, float g, float b) {
  // Through int32: the conversion SSE2 vectorises (unsigned has none).
  auto byte = [](float c) {
    return std::uint32_t(std::int32_t(std::min(std::max(c, 0.0f), 1.0f) * 255.0f + 0.5f));
  };
  return byte(r) | (byte(g) << 8) | (byte(b) << 16) | (0xFFu << 24);
}

}  // namespace cinesched::shading
