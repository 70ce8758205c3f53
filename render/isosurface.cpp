#include "render/isosurface.hpp"

#include <array>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "render/field.hpp"

namespace cinesched {

namespace {

// Cube corners are numbered c = x + 2y + 4z. An edge is the pair of corners
// (lo, hi) it joins, lo < hi.
using Edge = std::pair<int, int>;

/// Triangles (three edges each) for each of the 256 inside/outside patterns,
/// derived from first principles rather than transcribed: on each cube face,
/// every run of inside corners (walking the face counter-clockwise as seen
/// from outside) is cut off by one segment from where the walk leaves the
/// inside to where it entered. A crossing point is an exit on one of its two
/// faces and an entry on the other, so the segments chain into closed loops,
/// which are fanned into triangles. The rule only looks at a face's own
/// corners, so two cubes sharing an ambiguous face split it the same way and
/// the surface has no cracks.
struct McTable {
  std::array<std::vector<std::array<Edge, 3>>, 256> triangles;
};

McTable build_table() {
  McTable table;
  for (int mask = 0; mask < 256; ++mask) {
    auto inside = [mask](int c) { return (mask >> c) & 1; };
    std::vector<Edge> seg_from, seg_to;
    for (int axis = 0; axis < 3; ++axis) {
      const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
      for (int side = 0; side < 2; ++side) {
        // (u, v) = (0,0),(1,0),(1,1),(0,1) is counter-clockwise seen from +axis
        // because e_u x e_v = e_axis; the low face is walked the other way.
        static constexpr int kUv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        int ring[4];
        for (int n = 0; n < 4; ++n) {
          const int m = side == 1 ? n : (4 - n) % 4;
          ring[n] = (side << axis) | (kUv[m][0] << ua) | (kUv[m][1] << va);
        }
        auto edge = [&](int n) {
          const int a = ring[n], b = ring[(n + 1) % 4];
          return a < b ? Edge{a, b} : Edge{b, a};
        };
        for (int n = 0; n < 4; ++n) {
          // An exit at ring edge n (inside -> outside): walk back to the entry
          // that opened this inside run.
          if (!(inside(ring[n]) && !inside(ring[(n + 1) % 4]))) continue;
          int m = n;
          while (inside(ring[(m + 3) % 4])) m = (m + 3) % 4;
          seg_from.push_back(edge(n));
          seg_to.push_back(edge((m + 3) % 4));
        }
      }
    }
    std::vector<bool> used(seg_from.size(), false);
    for (std::size_t start = 0; start < seg_from.size(); ++start) {
      if (used[start]) continue;
      std::vector<Edge> loop;
      std::size_t s = start;
      while (!used[s]) {
        used[s] = true;
        loop.push_back(seg_from[s]);
        for (std::size_t t = 0; t < seg_from.size(); ++t) {
          if (!used[t] && seg_from[t] == seg_to[s]) {
            s = t;
            break;
          }
        }
      }
      for (std::size_t k = 1; k + 1 < loop.size(); ++k) {
        table.triangles[mask].push_back({loop[0], loop[k], loop[k + 1]});
      }
    }
  }
  return table;
}

const McTable& mc_table() {
  static const McTable table = build_table();
  return table;
}

}  // namespace

TriangleMesh marching_cubes(const Decomposition& d, int rank,
                            const std::function<float(const Vec3&)>& field, float iso) {
  const auto lo = d.cell_lo(rank), hi = d.cell_hi(rank);
  const int nx = hi[0] - lo[0] + 1, ny = hi[1] - lo[1] + 1, nz = hi[2] - lo[2] + 1;
  // Samples of the block's vertices, shared cell to cell.
  std::vector<float> values(std::size_t(nx) * ny * nz);
  std::vector<Vec3> points(values.size());
  auto local = [&](int i, int j, int k) { return (std::size_t(k) * ny + j) * nx + i; };
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vec3 p = d.vertex(lo[0] + i, lo[1] + j, lo[2] + k);
        points[local(i, j, k)] = p;
        values[local(i, j, k)] = field(p);
      }

  TriangleMesh mesh;
  std::unordered_map<std::uint64_t, std::uint32_t> edge_vertex;
  const McTable& table = mc_table();
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        std::size_t corner[8];
        int mask = 0;
        for (int c = 0; c < 8; ++c) {
          corner[c] = local(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          if (values[corner[c]] < iso) mask |= 1 << c;
        }
        for (const auto& tri : table.triangles[mask]) {
          std::uint32_t ids[3];
          for (int n = 0; n < 3; ++n) {
            // Corner lo of an edge has the smaller index on its one differing
            // axis, so interpolating from lo to hi is a fixed global order.
            const auto [a, b] = tri[n];
            const std::size_t pa = corner[a], pb = corner[b];
            const int axis = (a ^ b) == 1 ? 0 : (a ^ b) == 2 ? 1 : 2;
            const std::uint64_t key = std::uint64_t(pa) * 3 + std::uint64_t(axis);
            auto [it, fresh] = edge_vertex.try_emplace(key, std::uint32_t(mesh.vertex_count()));
            if (fresh) {
              const float fa = values[pa], fb = values[pb];
              const float t = (iso - fa) / (fb - fa);
              const Vec3 &p0 = points[pa], &p1 = points[pb];
              const Vec3 v{p0.x + t * (p1.x - p0.x), p0.y + t * (p1.y - p0.y),
                           p0.z + t * (p1.z - p0.z)};
              mesh.positions.insert(mesh.positions.end(), {v.x, v.y, v.z});
              mesh.scalars.push_back(synthetic_scalar(v, d.domain()));
            }
            ids[n] = it->second;
          }
          mesh.indices.insert(mesh.indices.end(), {ids[0], ids[1], ids[2]});
        }
      }
  return mesh;
}

TriangleMesh isosurface(const Decomposition& decomposition, int rank) {
  const Box domain = decomposition.domain();
  return marching_cubes(
      decomposition, rank, [&domain](const Vec3& p) { return synthetic_field(p, domain); },
      kIsovalue);
}

}  // namespace cinesched
