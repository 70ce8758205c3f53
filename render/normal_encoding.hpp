#pragma once
/// @brief Octahedral encoding of unit normals into two floats in [-1, 1] (explorable images).
///
/// The sphere is projected onto the octahedron |x|+|y|+|z| = 1 and the lower
/// half folded over the diagonals, so two floats hold any unit normal with
/// nearly uniform error. Explorable images store (u, v) in payload planes 1
/// and 2; background pixels hold (0, 0) and are told apart by depth = +inf.
#include <cmath>

#include <cinesched/render/geometry.hpp>

namespace cinesched {

struct Octahedral {
  float u = 0, v = 0;
};

inline float sign_not_zero(float a) { return a < 0.0f ? -1.0f : 1.0f; }

/// `n` need not be unit length, only non-zero.
inline Octahedral encode_octahedral(const Vec3& n) {
  // Selects rather than a branch, so renderer pixel loops vectorise.
  const float l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  const float u = n.x / l1, v = n.y / l1;
  const float fu = (1.0f - std::abs(v)) * sign_not_zero(u);
  const float fv = (1.0f - std::abs(u)) * sign_not_zero(v);
  const bool lower = n.z < 0.0f;
  return {lower ? fu : u, lower ? fv : v};
}

/// The unit normal (u, v) encodes.
inline Vec3 decode_octahedral(Octahedral e) {
  float x = e.u, y = e.v;
  const float z = 1.0f - std::abs(x) - std::abs(y);
  if (z < 0.0f) {
    const float fx = (1.0f - std::abs(y)) * sign_not_zero(x);
    const float fy = (1.0f - std::abs(x)) * sign_not_zero(y);
    x = fx;
    y = fy;
  }
  const float len = std::sqrt(x * x + y * y + z * z);
  return {x / len, y / len, z / len};
}

}  // namespace cinesched
