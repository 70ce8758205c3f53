#include "render/workload.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

#include "render/field.hpp"
#include "render/isosurface.hpp"
#include "render/mesh_file.hpp"

namespace cinesched {

namespace {

constexpr const char* kAllowed = "balanced, imbalanced, slice, isosurface, mesh:PATH";

/// Appends the cell faces of one axis-aligned patch of the global grid: the
/// plane `plane` along `axis`, cells [u0,u1) x [v0,v1) on the two other axes.
/// Every cell face is cut along the same diagonal with the same vertex order
/// whichever rank emits it, so a face two ranks share is the same two
/// triangles bit for bit (same depth, same normal, same scalar).
void add_patch(TriangleMesh& mesh, const Decomposition& d, int axis, int plane, int u0, int u1,
               int v0, int v1) {
  if (u0 >= u1 || v0 >= v1) return;
  // Cyclic (axis, u, v) makes e_u x e_v = +e_axis for every axis.
  const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
  const auto base = std::uint32_t(mesh.vertex_count());
  const int nu = u1 - u0 + 1;
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      int idx[3];
      idx[axis] = plane;
      idx[ua] = u;
      idx[va] = v;
      const Vec3 p = d.vertex(idx[0], idx[1], idx[2]);
      mesh.positions.insert(mesh.positions.end(), {p.x, p.y, p.z});
      mesh.scalars.push_back(synthetic_scalar(p, d.domain()));
    }
  }
  for (int v = 0; v < v1 - v0; ++v) {
    for (int u = 0; u < u1 - u0; ++u) {
      const std::uint32_t c00 = base + std::uint32_t(v * nu + u), c10 = c00 + 1,
                          c01 = c00 + std::uint32_t(nu), c11 = c01 + 1;
      mesh.indices.insert(mesh.indices.end(), {c00, c10, c11, c00, c11, c01});
    }
  }
}

/// The six faces of `rank`'s block; with `outer_only`, only those lying on the
/// boundary of the whole domain.
TriangleMesh block_faces(const Decomposition& d, int rank, bool outer_only) {
  TriangleMesh mesh;
  const auto lo = d.cell_lo(rank), hi = d.cell_hi(rank);
  for (int a = 0; a < 3; ++a) {
    const int ua = (a + 1) % 3, va = (a + 2) % 3;
    if (!outer_only || lo[a] == 0) add_patch(mesh, d, a, lo[a], lo[ua], hi[ua], lo[va], hi[va]);
    if (!outer_only || hi[a] == d.cells())
      add_patch(mesh, d, a, hi[a], lo[ua], hi[ua], lo[va], hi[va]);
  }
  return mesh;
}

/// The rank's pieces of the three axis planes through grid index cells/2 (the
/// centre for even cell counts). A plane on a block boundary belongs to the
/// block above it only (half-open ranges), so each cell face has one owner.
TriangleMesh slices(const Decomposition& d, int rank) {
  TriangleMesh mesh;
  const auto lo = d.cell_lo(rank), hi = d.cell_hi(rank);
  const int mid = d.cells() / 2;
  for (int a = 0; a < 3; ++a) {
    if (lo[a] > mid || mid >= hi[a]) continue;
    const int ua = (a + 1) % 3, va = (a + 2) % 3;
    add_patch(mesh, d, a, mid, lo[ua], hi[ua], lo[va], hi[va]);
  }
  return mesh;
}

}  // namespace

WorkloadSpec parse_workload(std::string_view text) {
  if (text == "balanced") return {WorkloadKind::balanced, {}};
  if (text == "imbalanced") return {WorkloadKind::imbalanced, {}};
  if (text == "slice") return {WorkloadKind::slice, {}};
  if (text == "isosurface") return {WorkloadKind::isosurface, {}};
  if (text.starts_with("mesh:") && text.size() > 5) {
    return {WorkloadKind::mesh, std::string(text.substr(5))};
  }
  throw std::invalid_argument("unknown workload '" + std::string(text) + "'; allowed: " + kAllowed);
}

std::string to_string(const WorkloadSpec& spec) {
  switch (spec.kind) {
    case WorkloadKind::balanced:
      return "balanced";
    case WorkloadKind::imbalanced:
      return "imbalanced";
    case WorkloadKind::slice:
      return "slice";
    case WorkloadKind::isosurface:
      return "isosurface";
    case WorkloadKind::mesh:
      return "mesh:" + spec.mesh_path;
  }
  return "unknown";
}

Box workload_domain(const WorkloadSpec& spec, const Box& default_domain) {
  if (spec.kind != WorkloadKind::mesh) return default_domain;
  return mesh_domain(read_mesh(spec.mesh_path, spec.colour_by));
}

namespace {

// Bytes per vertex and per triangle of a built block, from a balanced
// workload of 512 cells on one rank (3.1 M triangles, 1.6 M vertices,
// 468 MB above the process without geometry). The mesh: positions and
// scalar (16 B), indices (12 B). The Renderer: Embree's vertex (12 B) and
// index (12 B) copies, the corner scalars (12 B) and the BVH (about 100 B).
constexpr double kMeshVertexBytes = 16, kMeshTriangleBytes = 12;
constexpr double kRendererVertexBytes = 12, kRendererTriangleBytes = 124;
// Marching cubes samples a point and a value per block vertex (16 B) and
// keeps one edge-to-vertex map entry per output vertex (about 40 B). The
// synthetic isosurface crosses a block in at most about 11 triangles per
// cell of the block's three mid-planes (measured at 64 and 128 cells: 7.3
// on one rank, 10.8 in the densest block of 8 ranks).
constexpr double kSampleBytes = 16, kEdgeMapBytes = 40, kIsoTrianglesPerCell = 11;

struct Counts {
  double vertices = 0, triangles = 0;
  void add_patch(double u, double v) {
    vertices += (u + 1) * (v + 1);
    triangles += 2 * u * v;
  }
};

}  // namespace

std::uint64_t workload_bytes(const WorkloadSpec& spec, const Decomposition& d, int rank) {
  if (spec.kind == WorkloadKind::mesh) return 0;
  const auto lo = d.cell_lo(rank), hi = d.cell_hi(rank);
  double e[3];
  for (int a = 0; a < 3; ++a) e[a] = hi[a] - lo[a];
  Counts c;
  double transient = 0;  // held while building only, before the Renderer exists
  for (int a = 0; a < 3; ++a) {
    const double u = e[(a + 1) % 3], v = e[(a + 2) % 3];
    switch (spec.kind) {
      case WorkloadKind::balanced:
        c.add_patch(u, v);
        c.add_patch(u, v);
        break;
      case WorkloadKind::imbalanced:
        if (lo[a] == 0) c.add_patch(u, v);
        if (hi[a] == d.cells()) c.add_patch(u, v);
        break;
      case WorkloadKind::slice:
        if (lo[a] <= d.cells() / 2 && d.cells() / 2 < hi[a]) c.add_patch(u, v);
        break;
      case WorkloadKind::isosurface:
        c.triangles += kIsoTrianglesPerCell * u * v;
        break;
      case WorkloadKind::mesh:
        break;
    }
  }
  if (spec.kind == WorkloadKind::isosurface) {
    c.vertices = c.triangles / 2;  // a closed surface's vertices are half its triangles
    transient = (e[0] + 1) * (e[1] + 1) * (e[2] + 1) * kSampleBytes + c.vertices * kEdgeMapBytes;
  }
  const double mesh = c.vertices * kMeshVertexBytes + c.triangles * kMeshTriangleBytes;
  const double renderer = c.vertices * kRendererVertexBytes + c.triangles * kRendererTriangleBytes;
  // build_scene holds the mesh while the Renderer is built from it.
  const double bytes = std::max(mesh + transient, mesh + renderer);
  return std::uint64_t(std::min(bytes, 1.8e19));
}

RankGeometry workload_geometry(const WorkloadSpec& spec, const Box& default_domain, int ranks,
                               int cells, int rank) {
  if (spec.kind != WorkloadKind::mesh) {
    Decomposition d(ranks, cells, default_domain);
    TriangleMesh mine = build_workload(spec, d, rank);
    return {std::move(d), rank, std::move(mine)};
  }
  // One read gives both: the bounds every rank decomposes and this rank's part.
  const TriangleMesh whole = read_mesh(spec.mesh_path, spec.colour_by);
  Decomposition d(ranks, cells, mesh_domain(whole));
  if (rank < 0 || rank >= ranks) {
    throw std::out_of_range("rank " + std::to_string(rank) + " outside [0, " +
                            std::to_string(ranks) + ")");
  }
  TriangleMesh mine = partition_mesh(whole, d, rank);
  return {std::move(d), rank, std::move(mine)};
}

TriangleMesh build_workload(const WorkloadSpec& spec, const Decomposition& decomposition,
                            int rank) {
  if (rank < 0 || rank >= decomposition.ranks()) {
    throw std::out_of_range("rank " + std::to_string(rank) + " outside [0, " +
                            std::to_string(decomposition.ranks()) + ")");
  }
  switch (spec.kind) {
    case WorkloadKind::balanced:
      return block_faces(decomposition, rank, false);
    case WorkloadKind::imbalanced:
      return block_faces(decomposition, rank, true);
    case WorkloadKind::slice:
      return slices(decomposition, rank);
    case WorkloadKind::isosurface:
      return isosurface(decomposition, rank);
    case WorkloadKind::mesh:
      return partition_mesh(read_mesh(spec.mesh_path, spec.colour_by), decomposition, rank);
  }
  throw std::invalid_argument("unknown workload kind");
}

}  // namespace cinesched
