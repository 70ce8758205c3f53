#include "render/recolour.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>

#include "render/normal_encoding.hpp"
#include "render/shading.hpp"

namespace cinesched {

Image recolour(const Image& explorable, const ScalarColouring& colouring,
               const std::array<float, 3>& view_direction) {
  if (explorable.type() != ImageType::explorable)
    throw std::invalid_argument("recolour: the image is not explorable");
  Image out(ImageType::static_color, explorable.width(), explorable.height());
  const auto depth = explorable.depth();
  const auto scalar = explorable.plane(0), nu = explorable.plane(1), nv = explorable.plane(2);
  auto out_depth = out.depth();
  auto colour = out.plane(0);
  const float scale = colouring.hi > colouring.lo ? 1.0f / (colouring.hi - colouring.lo) : 0.0f;
  const std::array<float, 3>* table = colour_table(colouring.map);
  for (std::size_t p = 0; p < explorable.pixels(); ++p) {
    out_depth[p] = depth[p];
    if (depth[p] == kBackgroundDepth) continue;  // stays 0: transparent
    const Vec3 n = decode_octahedral({std::bit_cast<float>(nu[p]), std::bit_cast<float>(nv[p])});
    const float shade =
        shading::shade(n.x * view_direction[0] + n.y * view_direction[1] + n.z * view_direction[2]);
    const float* c = shading::kBase;
    if (colouring.enabled) {
      c = table[colour_index((std::bit_cast<float>(scalar[p]) - colouring.lo) * scale)].data();
    }
    colour[p] = shading::pack_rgba(c[0] * shade, c[1] * shade, c[2] * shade);
  }
  return out;
}

std::optional<std::array<float, 2>> scalar_range(const Image& explorable) {
  std::optional<std::array<float, 2>> range;
  const auto depth = explorable.depth();
  const auto scalar = explorable.plane(0);
  for (std::size_t p = 0; p < explorable.pixels(); ++p) {
    const float s = std::bit_cast<float>(scalar[p]);
    if (depth[p] == kBackgroundDepth || !std::isfinite(s)) continue;
    if (!range) range = std::array<float, 2>{s, s};
    (*range)[0] = std::min((*range)[0], s);
    (*range)[1] = std::max((*range)[1], s);
  }
  return range;
}

std::array<float, 3> view_direction(float phi, float theta) {
  constexpr double kDegree = 3.14159265358979323846 / 180.0;
  const double p = phi * kDegree, t = theta * kDegree;
  return {float(-std::sin(t) * std::cos(p)), float(-std::sin(t) * std::sin(p)),
          float(-std::cos(t))};
}

}  // namespace cinesched
