#pragma once
/// @brief Triangle meshes from PLY, OBJ or STL files, partitioned over the block grid.
#include <string>

#include "render/decomposition.hpp"
#include "render/geometry.hpp"

namespace cinesched {

/// Every triangle of every mesh in the file (Assimp, triangulated, identical
/// vertices joined), with synthetic_field of the file's bounds as the scalar.
/// Throws std::runtime_error with Assimp's message when the file cannot be read.
TriangleMesh read_mesh(const std::string& path);

/// Axis-aligned bounds of the mesh's vertices: the domain a mesh workload's
/// Decomposition should use.
Box mesh_bounds(const TriangleMesh& mesh);

/// The triangles whose centroid falls in `rank`'s block (cells of the global
/// grid, half-open; centroids outside the domain go to the nearest block), so
/// every triangle has exactly one owner for any rank count.
TriangleMesh partition_mesh(const TriangleMesh& mesh, const Decomposition& decomposition, int rank);

}  // namespace cinesched
