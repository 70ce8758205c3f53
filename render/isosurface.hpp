#pragma once
/// @brief Marching cubes of the synthetic field over one rank's cells of the global grid.
#include <functional>

#include <cinesched/render/decomposition.hpp>
#include <cinesched/render/geometry.hpp>

namespace cinesched {

/// Triangles of the level set `field == iso` inside `rank`'s cells. A vertex on
/// an edge two ranks share is computed from the edge's global end points in a
/// fixed order, so neighbouring ranks' surfaces meet without cracks. Vertex
/// scalars are synthetic_scalar.
TriangleMesh marching_cubes(const Decomposition& decomposition, int rank,
                            const std::function<float(const Vec3&)>& field, float iso);

/// The isosurface workload: marching_cubes of synthetic_field at kIsovalue.
TriangleMesh isosurface(const Decomposition& decomposition, int rank);

}  // namespace cinesched
