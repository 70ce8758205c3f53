#include "render/mesh_file.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include "render/field.hpp"

namespace cinesched {

TriangleMesh read_mesh(const std::string& path) {
  Assimp::Importer importer;
  // Points and lines carry no surface to render; dropping them keeps every
  // face a triangle after aiProcess_Triangulate.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                  aiProcess_SortByPType | aiProcess_PreTransformVertices);
  if (scene == nullptr) {
    throw std::runtime_error("cannot read mesh '" + path + "': " + importer.GetErrorString());
  }
  TriangleMesh mesh;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* in = scene->mMeshes[m];
    const auto base = std::uint32_t(mesh.vertex_count());
    for (unsigned v = 0; v < in->mNumVertices; ++v) {
      const aiVector3D& p = in->mVertices[v];
      mesh.positions.insert(mesh.positions.end(), {p.x, p.y, p.z});
    }
    for (unsigned f = 0; f < in->mNumFaces; ++f) {
      const aiFace& face = in->mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh.indices.insert(mesh.indices.end(), {base + face.mIndices[0], base + face.mIndices[1],
                                               base + face.mIndices[2]});
    }
  }
  if (mesh.indices.empty()) throw std::runtime_error("mesh '" + path + "' holds no triangles");
  const Box bounds = mesh_bounds(mesh);
  mesh.scalars.reserve(mesh.vertex_count());
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
    const float* p = &mesh.positions[3 * v];
    mesh.scalars.push_back(synthetic_scalar({p[0], p[1], p[2]}, bounds));
  }
  return mesh;
}

Box mesh_bounds(const TriangleMesh& mesh) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  Box box{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
    const float* p = &mesh.positions[3 * v];
    box.lo = {std::min(box.lo.x, p[0]), std::min(box.lo.y, p[1]), std::min(box.lo.z, p[2])};
    box.hi = {std::max(box.hi.x, p[0]), std::max(box.hi.y, p[1]), std::max(box.hi.z, p[2])};
  }
  return box;
}

TriangleMesh partition_mesh(const TriangleMesh& mesh, const Decomposition& d, int rank) {
  const Box& dom = d.domain();
  const auto grid = d.grid();
  // Block boundaries per axis as cell indices, so ownership follows the same
  // integer grid as every other workload.
  auto cell_of = [&](double c, float lo, float hi) {
    const double t = (c - lo) / (double(hi) - lo) * d.cells();
    return std::clamp(int(std::floor(t)), 0, d.cells() - 1);
  };
  auto block_of = [&](int cell, int axis) {
    // Inverse of lo = b * cells / grid: the largest b whose first cell <= cell.
    int b = int((std::int64_t(cell) * grid[axis] + grid[axis]) / d.cells());
    b = std::min(b, grid[axis] - 1);
    while (b > 0 && std::int64_t(b) * d.cells() / grid[axis] > cell) --b;
    while (b + 1 < grid[axis] && std::int64_t(b + 1) * d.cells() / grid[axis] <= cell) ++b;
    return b;
  };
  const auto mine = d.block_coords(rank);
  TriangleMesh out;
  std::unordered_map<std::uint32_t, std::uint32_t> remap;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const std::uint32_t* tri = &mesh.indices[3 * t];
    double c[3] = {0, 0, 0};
    for (int n = 0; n < 3; ++n)
      for (int a = 0; a < 3; ++a) c[a] += mesh.positions[3 * tri[n] + a];
    const int bx = block_of(cell_of(c[0] / 3, dom.lo.x, dom.hi.x), 0);
    const int by = block_of(cell_of(c[1] / 3, dom.lo.y, dom.hi.y), 1);
    const int bz = block_of(cell_of(c[2] / 3, dom.lo.z, dom.hi.z), 2);
    if (bx != mine[0] || by != mine[1] || bz != mine[2]) continue;
    for (int n = 0; n < 3; ++n) {
      auto [it, fresh] = remap.try_emplace(tri[n], std::uint32_t(out.vertex_count()));
      if (fresh) {
        const float* p = &mesh.positions[3 * tri[n]];
        out.positions.insert(out.positions.end(), {p[0], p[1], p[2]});
        out.scalars.push_back(mesh.scalars.empty() ? 0.0f : mesh.scalars[tri[n]]);
      }
      out.indices.push_back(it->second);
    }
  }
  return out;
}

}  // namespace cinesched
