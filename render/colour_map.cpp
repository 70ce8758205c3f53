#include "render/colour_map.hpp"

#include <algorithm>
#include <cmath>

namespace cinesched {
namespace {

// At t = 0, 1/8, ..., 1.
constexpr float kRamp[9][3] = {
    {0.267f, 0.005f, 0.329f}, {0.283f, 0.141f, 0.458f}, {0.254f, 0.265f, 0.530f},
    {0.207f, 0.372f, 0.553f}, {0.164f, 0.471f, 0.558f}, {0.128f, 0.567f, 0.551f},
    {0.208f, 0.718f, 0.473f}, {0.565f, 0.843f, 0.263f}, {0.993f, 0.906f, 0.144f}};

}  // namespace

std::array<float, 3> colour_ramp(float t) {
  // NaN goes to the first colour rather than into an index.
  t = std::isnan(t) ? 0.0f : std::clamp(t, 0.0f, 1.0f);
  const float x = t * 8.0f;
  const int k = std::min(int(x), 7);
  const float f = x - float(k);
  std::array<float, 3> c;
  for (int i = 0; i < 3; ++i) c[i] = kRamp[k][i] + f * (kRamp[k + 1][i] - kRamp[k][i]);
  return c;
}

}  // namespace cinesched
