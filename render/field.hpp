#pragma once
/// @brief Synthetic fields every workload samples: pure functions of position in the domain.
#include "render/geometry.hpp"

namespace cinesched {

/// The field the isosurface workload contours at kIsovalue. Independent of the
/// rank count, so the isosurface is one scene for any P.
float synthetic_field(const Vec3& p, const Box& domain);

/// The per-vertex scalar of every workload (what explorable images record): a
/// smooth "flux" falling off from a source point, like Kripke's.
float synthetic_scalar(const Vec3& p, const Box& domain);

inline constexpr float kIsovalue = 0.0f;

}  // namespace cinesched
