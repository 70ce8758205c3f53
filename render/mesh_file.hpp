#pragma once
/// @brief Triangle meshes from PLY, OBJ or STL files, checked, partitioned over the block grid.
#include <stdexcept>
#include <string>

#include "render/decomposition.hpp"
#include "render/geometry.hpp"

namespace cinesched {

/// A mesh file that cannot be rendered; the message names the file and says
/// what is wrong with it. The caller's input: a std::invalid_argument.
class MeshFileError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// Every triangle of every mesh in the file (Assimp, triangulated, identical
/// vertices joined; points and lines dropped), with the height (z) of each
/// vertex as its scalar, or with `colour_by` the PLY file's vertex property of
/// that name (MeshFileError naming the properties there are if none is).
/// Throws MeshFileError unless the file can be read, holds at least one
/// triangle, every coordinate and the extent along every axis are finite and
/// every index names a vertex; a PLY file must also hold every element its
/// header declares (render/ply_check.hpp), which Assimp does not check.
TriangleMesh read_mesh(const std::string& path, const std::string& colour_by = {});

/// Axis-aligned bounds of the mesh's vertices.
Box mesh_bounds(const TriangleMesh& mesh);

/// The box a mesh workload decomposes: mesh_bounds, a flat axis widened so
/// that every axis has lo < hi, within a float's finite range.
Box mesh_domain(const TriangleMesh& mesh);

/// The triangles whose centroid falls in `rank`'s block (cells of the global
/// grid, half-open; centroids outside the domain go to the nearest block), so
/// every triangle has exactly one owner for any rank count.
TriangleMesh partition_mesh(const TriangleMesh& mesh, const Decomposition& decomposition, int rank);

}  // namespace cinesched
