#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "render/camera.hpp"
#include "render/colour_map.hpp"
#include "render/decomposition.hpp"
#include "render/image.hpp"
#include "render/isosurface.hpp"
#include "render/mesh_file.hpp"
#include "render/normal_encoding.hpp"
#include "render/primary_rays.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"

namespace cinesched {
namespace {

const Box kUnit{{0, 0, 0}, {1, 1, 1}};
const std::vector<int> kRankCounts{1, 2, 3, 4, 6, 7, 8, 12, 27};

float length(const Vec3& v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z); }
float dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

/// The triangles of a mesh as sorted 9-float tuples: what the scene is,
/// independent of vertex numbering and triangle order.
std::vector<std::array<float, 9>> triangle_set(const std::vector<TriangleMesh>& meshes) {
  std::vector<std::array<float, 9>> out;
  for (const auto& m : meshes) {
    for (std::size_t t = 0; t < m.triangle_count(); ++t) {
      std::array<float, 9> tri{};
      for (int n = 0; n < 3; ++n)
        for (int a = 0; a < 3; ++a) tri[3 * n + a] = m.positions[3 * m.indices[3 * t + n] + a];
      out.push_back(tri);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<TriangleMesh> all_ranks(const WorkloadSpec& spec, const Decomposition& d) {
  std::vector<TriangleMesh> meshes;
  for (int r = 0; r < d.ranks(); ++r) meshes.push_back(build_workload(spec, d, r));
  return meshes;
}

std::size_t hit_pixels(const Image& image) {
  return std::size_t(std::count_if(image.depth().begin(), image.depth().end(),
                                   [](float z) { return z != kBackgroundDepth; }));
}

TEST(FactorRanks, KnownCases) {
  EXPECT_EQ(factor_ranks(1), (std::array<int, 3>{1, 1, 1}));
  EXPECT_EQ(factor_ranks(7), (std::array<int, 3>{7, 1, 1}));
  EXPECT_EQ(factor_ranks(8), (std::array<int, 3>{2, 2, 2}));
  EXPECT_EQ(factor_ranks(12), (std::array<int, 3>{3, 2, 2}));
  EXPECT_EQ(factor_ranks(18), (std::array<int, 3>{3, 3, 2}));
  EXPECT_EQ(factor_ranks(512), (std::array<int, 3>{8, 8, 8}));
  EXPECT_EQ(factor_ranks(4096), (std::array<int, 3>{16, 16, 16}));
  EXPECT_THROW(factor_ranks(0), std::invalid_argument);
}

TEST(FactorRanks, ProductSortedAndNoBetterSplit) {
  for (int p = 1; p <= 300; ++p) {
    const auto f = factor_ranks(p);
    EXPECT_EQ(f[0] * f[1] * f[2], p);
    EXPECT_GE(f[0], f[1]);
    EXPECT_GE(f[1], f[2]);
    for (int a = 1; a <= p; ++a)
      for (int b = 1; a * b <= p; ++b)
        if (p % (a * b) == 0) {
          EXPECT_LE(f[0] + f[1] + f[2], a + b + p / (a * b)) << p;
        }
  }
}

TEST(Decomposition, BlocksTileTheGridEvenly) {
  for (int p : kRankCounts) {
    const Decomposition d(p, 30, kUnit);
    std::size_t cells = 0;
    for (int r = 0; r < p; ++r) {
      const auto lo = d.cell_lo(r), hi = d.cell_hi(r);
      std::size_t n = 1;
      for (int a = 0; a < 3; ++a) {
        const int width = hi[a] - lo[a];
        EXPECT_GE(width, 30 / d.grid()[a]);
        EXPECT_LE(width, (30 + d.grid()[a] - 1) / d.grid()[a]);
        n *= std::size_t(width);
      }
      cells += n;
    }
    EXPECT_EQ(cells, std::size_t(30) * 30 * 30) << p;
    const auto last = d.cell_hi(p - 1);
    EXPECT_EQ(last, (std::array<int, 3>{30, 30, 30}));
  }
  EXPECT_THROW(Decomposition(8, 1, kUnit), std::invalid_argument);
}

TEST(Decomposition, VertexDependsOnGlobalIndexOnly) {
  const Box box{{-1.3f, 0.1f, 2.0f}, {2.7f, 0.9f, 5.5f}};
  const Decomposition one(1, 24, box), many(27, 24, box);
  EXPECT_EQ(one.vertex(24, 24, 24), box.hi);
  EXPECT_EQ(one.vertex(0, 0, 0), box.lo);
  for (int r = 0; r < 27; ++r) {
    const Box b = many.bounds(r);
    const auto lo = many.cell_lo(r);
    EXPECT_EQ(b.lo, one.vertex(lo[0], lo[1], lo[2]));
  }
}

TEST(Workload, ParseAndName) {
  for (const char* name : {"balanced", "imbalanced", "slice", "isosurface"}) {
    EXPECT_EQ(to_string(parse_workload(name)), name);
  }
  const auto mesh = parse_workload("mesh:/data/bunny.ply");
  EXPECT_EQ(mesh.kind, WorkloadKind::mesh);
  EXPECT_EQ(mesh.mesh_path, "/data/bunny.ply");
  EXPECT_EQ(to_string(mesh), "mesh:/data/bunny.ply");
  for (const char* bad : {"", "mesh:", "Balanced", "cube"}) {
    try {
      parse_workload(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("balanced, imbalanced, slice, isosurface, mesh:PATH"),
                std::string::npos);
    }
  }
}

TEST(Workload, BalancedIsEveryBlocksSurface) {
  for (int p : kRankCounts) {
    const Decomposition d(p, 28, kUnit);
    for (int r = 0; r < p; ++r) {
      const auto lo = d.cell_lo(r), hi = d.cell_hi(r);
      const std::size_t nx = hi[0] - lo[0], ny = hi[1] - lo[1], nz = hi[2] - lo[2];
      const TriangleMesh m = build_workload(parse_workload("balanced"), d, r);
      EXPECT_EQ(m.triangle_count(), 4 * (nx * ny + ny * nz + nx * nz)) << p << " rank " << r;
      EXPECT_EQ(m.scalars.size(), m.vertex_count());
    }
  }
}

TEST(Workload, ImbalancedIsTheDomainSurfaceForAnyP) {
  const int cells = 20;
  const auto spec = parse_workload("imbalanced");
  const auto reference = triangle_set(all_ranks(spec, Decomposition(1, cells, kUnit)));
  EXPECT_EQ(reference.size(), std::size_t(12 * cells * cells));
  for (int p : {1, 2, 3, 4, 8, 12, 27}) {
    const Decomposition d(p, cells, kUnit);
    std::size_t total = 0;
    for (int r = 0; r < p; ++r) {
      const auto b = d.block_coords(r);
      const auto lo = d.cell_lo(r), hi = d.cell_hi(r);
      std::size_t expected = 0;
      for (int a = 0; a < 3; ++a) {
        const std::size_t face =
            std::size_t(hi[(a + 1) % 3] - lo[(a + 1) % 3]) * (hi[(a + 2) % 3] - lo[(a + 2) % 3]);
        const int sides = (b[a] == 0) + (b[a] == d.grid()[a] - 1);
        expected += 2 * face * std::size_t(sides);
      }
      const std::size_t got = build_workload(spec, d, r).triangle_count();
      EXPECT_EQ(got, expected) << "P=" << p << " rank " << r;
      total += got;
    }
    EXPECT_EQ(total, std::size_t(12 * cells * cells)) << p;
    // Bitwise the same triangles, not only as many.
    EXPECT_EQ(triangle_set(all_ranks(spec, d)), reference) << p;
  }
}

TEST(Workload, SliceIsThreeCentrePlanesForAnyP) {
  const int cells = 18, mid = cells / 2;
  const auto spec = parse_workload("slice");
  const auto reference = triangle_set(all_ranks(spec, Decomposition(1, cells, kUnit)));
  EXPECT_EQ(reference.size(), std::size_t(6 * cells * cells));
  for (int p : kRankCounts) {
    const Decomposition d(p, cells, kUnit);
    std::size_t total = 0;
    for (int r = 0; r < p; ++r) {
      const auto lo = d.cell_lo(r), hi = d.cell_hi(r);
      std::size_t expected = 0;
      for (int a = 0; a < 3; ++a) {
        if (lo[a] <= mid && mid < hi[a]) {
          expected += 2 * std::size_t(hi[(a + 1) % 3] - lo[(a + 1) % 3]) *
                      std::size_t(hi[(a + 2) % 3] - lo[(a + 2) % 3]);
        }
      }
      const TriangleMesh m = build_workload(spec, d, r);
      EXPECT_EQ(m.triangle_count(), expected) << "P=" << p << " rank " << r;
      total += m.triangle_count();
      // Every vertex lies on a centre plane and inside the rank's block.
      const Box b = d.bounds(r);
      for (std::size_t v = 0; v < m.vertex_count(); ++v) {
        const float* q = &m.positions[3 * v];
        EXPECT_TRUE(q[0] == 0.5f || q[1] == 0.5f || q[2] == 0.5f);
        EXPECT_TRUE(q[0] >= b.lo.x && q[0] <= b.hi.x && q[1] >= b.lo.y && q[1] <= b.hi.y &&
                    q[2] >= b.lo.z && q[2] <= b.hi.z);
      }
    }
    EXPECT_EQ(total, std::size_t(6 * cells * cells)) << p;
    EXPECT_EQ(triangle_set(all_ranks(spec, d)), reference) << p;
  }
}

TEST(Workload, IsosurfaceIsOneCracklessSurfaceForAnyP) {
  const int cells = 24;
  const auto spec = parse_workload("isosurface");
  const TriangleMesh whole = build_workload(spec, Decomposition(1, cells, kUnit), 0);
  ASSERT_GT(whole.triangle_count(), 1000u);
  // Marching cubes leaves open edges only on the domain boundary: elsewhere
  // each edge is used once in each direction (closed and consistently wound).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> directed;
  for (std::size_t t = 0; t < whole.triangle_count(); ++t)
    for (int n = 0; n < 3; ++n)
      directed.emplace_back(whole.indices[3 * t + n], whole.indices[3 * t + (n + 1) % 3]);
  std::sort(directed.begin(), directed.end());
  auto on_boundary = [&](std::uint32_t v) {
    for (int a = 0; a < 3; ++a) {
      const float c = whole.positions[3 * v + a];
      if (c == 0.0f || c == 1.0f) return true;
    }
    return false;
  };
  std::size_t open = 0;
  for (const auto& [a, b] : directed) {
    const bool twin = std::binary_search(directed.begin(), directed.end(), std::pair{b, a});
    const bool duplicate = std::upper_bound(directed.begin(), directed.end(), std::pair{a, b}) -
                               std::lower_bound(directed.begin(), directed.end(), std::pair{a, b}) >
                           1;
    EXPECT_FALSE(duplicate);
    if (!twin) {
      ++open;
      EXPECT_TRUE(on_boundary(a) && on_boundary(b)) << a << "-" << b;
    }
  }
  EXPECT_GT(open, 0u);  // the sheet is clipped by the domain
  const auto reference = triangle_set({whole});
  for (int p : {2, 8, 12, 27}) {
    EXPECT_EQ(triangle_set(all_ranks(spec, Decomposition(p, cells, kUnit))), reference) << p;
  }
}

TEST(Workload, IsosurfaceLoadLooksLikeKripke) {
  // Paper §4.2.5: about 65 % of ranks hold geometry; a few hold many times the
  // median. Tolerance: share within 0.55..0.75 at 3^3 and 4^3 blocks.
  const int cells = 64;
  for (int p : {27, 64}) {
    const Decomposition d(p, cells, kUnit);
    std::vector<std::size_t> counts;
    for (int r = 0; r < p; ++r)
      counts.push_back(build_workload(parse_workload("isosurface"), d, r).triangle_count());
    std::vector<std::size_t> busy;
    std::copy_if(counts.begin(), counts.end(), std::back_inserter(busy),
                 [](std::size_t n) { return n > 0; });
    const double share = double(busy.size()) / p;
    EXPECT_GE(share, 0.55) << p;
    EXPECT_LE(share, 0.75) << p;
    std::sort(busy.begin(), busy.end());
    const double median = double(busy[busy.size() / 2]);
    const double heaviest = double(busy.back());
    const auto heavy = std::count_if(busy.begin(), busy.end(),
                                     [&](std::size_t n) { return double(n) > 3 * median; });
    if (p == 64) {
      EXPECT_GT(heaviest, 4 * median);
      EXPECT_GE(heavy, 1);
      EXPECT_LE(heavy, p / 10);
    } else {
      EXPECT_GT(heaviest, 2 * median);
    }
  }
}

/// A wavy height-field sheet over [0,2]x[0,1] of 2*n*n triangles, every
/// coordinate a multiple of 1/16 so a text file holds it exactly.
TriangleMesh wavy_sheet(int n) {
  TriangleMesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float z = float((i * 7 + j * 3) % 5) / 16.0f;
      m.positions.insert(m.positions.end(), {2.0f * i / n, float(j) / n, z});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto a = std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1),
                 e = c + 1;
      m.indices.insert(m.indices.end(), {a, b, e, a, e, c});
    }
  return m;
}

class MeshFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("cinesched_render_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

void write_obj(const std::filesystem::path& path, const TriangleMesh& m) {
  std::ofstream out(path);
  for (std::size_t v = 0; v < m.vertex_count(); ++v)
    out << "v " << m.positions[3 * v] << ' ' << m.positions[3 * v + 1] << ' '
        << m.positions[3 * v + 2] << '\n';
  for (std::size_t t = 0; t < m.triangle_count(); ++t)
    out << "f " << m.indices[3 * t] + 1 << ' ' << m.indices[3 * t + 1] + 1 << ' '
        << m.indices[3 * t + 2] + 1 << '\n';
}

void write_stl(const std::filesystem::path& path, const TriangleMesh& m) {
  std::ofstream out(path);
  out << "solid sheet\n";
  for (std::size_t t = 0; t < m.triangle_count(); ++t) {
    out << " facet normal 0 0 1\n  outer loop\n";
    for (int n = 0; n < 3; ++n) {
      const float* p = &m.positions[3 * m.indices[3 * t + n]];
      out << "   vertex " << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
    }
    out << "  endloop\n endfacet\n";
  }
  out << "endsolid sheet\n";
}

TEST_F(MeshFile, ReadsObjAndStlAndPartitionsByCentroid) {
  const TriangleMesh sheet = wavy_sheet(20);
  write_obj(dir_ / "sheet.obj", sheet);
  write_stl(dir_ / "sheet.stl", sheet);
  for (const char* name : {"sheet.obj", "sheet.stl"}) {
    const auto spec = parse_workload("mesh:" + (dir_ / name).string());
    const TriangleMesh read = read_mesh(spec.mesh_path);
    ASSERT_EQ(read.scalars.size(), read.vertex_count());
    EXPECT_EQ(triangle_set({read}).size(), sheet.triangle_count());
    // Same triangles up to rotation of each one's vertex list.
    auto canonical = [](std::vector<std::array<float, 9>> tris) {
      for (auto& t : tris) {
        std::array<float, 9> best = t;
        for (int r = 1; r < 3; ++r) {
          std::array<float, 9> rot{};
          for (int k = 0; k < 9; ++k) rot[k] = t[(k + 3 * r) % 9];
          best = std::min(best, rot);
        }
        t = best;
      }
      std::sort(tris.begin(), tris.end());
      return tris;
    };
    EXPECT_EQ(canonical(triangle_set({read})), canonical(triangle_set({sheet}))) << name;

    const Box domain = workload_domain(spec, kUnit);
    EXPECT_EQ(domain.lo, (Vec3{0, 0, 0}));
    EXPECT_EQ(domain.hi, (Vec3{2, 1, 0.25f}));
    for (int p : {1, 2, 3, 4, 8, 12}) {
      const Decomposition d(p, 12, domain);
      std::size_t total = 0;
      for (int r = 0; r < p; ++r) {
        const TriangleMesh part = build_workload(spec, d, r);
        total += part.triangle_count();
        const Box b = d.bounds(r);
        for (std::size_t t = 0; t < part.triangle_count(); ++t) {
          float c[3] = {0, 0, 0};
          for (int n = 0; n < 3; ++n)
            for (int a = 0; a < 3; ++a) c[a] += part.positions[3 * part.indices[3 * t + n] + a] / 3;
          EXPECT_TRUE(c[0] >= b.lo.x - 1e-6f && c[0] <= b.hi.x + 1e-6f && c[1] >= b.lo.y - 1e-6f &&
                      c[1] <= b.hi.y + 1e-6f && c[2] >= b.lo.z - 1e-6f && c[2] <= b.hi.z + 1e-6f);
        }
      }
      EXPECT_EQ(total, sheet.triangle_count()) << name << " P=" << p;
      EXPECT_EQ(canonical(triangle_set(all_ranks(spec, d))), canonical(triangle_set({sheet})));
    }
  }
}

// Little-endian or big-endian bytes of a value, for binary PLY bodies.
template <class T>
std::string bytes_of(T value, bool big_endian = false) {
  std::string out(sizeof value, '\0');
  std::memcpy(out.data(), &value, sizeof value);
  if (big_endian) std::reverse(out.begin(), out.end());
  return out;
}

std::string ply_header(const std::string& format, int vertices, int faces) {
  return "ply\nformat " + format + " 1.0\ncomment made by render_test\nelement vertex " +
         std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
         std::to_string(faces) + "\nproperty list uchar int vertex_indices\nend_header\n";
}

// Three vertices and the faces `faces` (three indices each), binary.
std::string binary_ply(const std::vector<float>& xyz, const std::vector<int>& faces,
                       bool big_endian = false, int declared_faces = -1) {
  std::string out =
      ply_header(big_endian ? "binary_big_endian" : "binary_little_endian", int(xyz.size() / 3),
                 declared_faces >= 0 ? declared_faces : int(faces.size() / 3));
  for (float c : xyz) out += bytes_of(c, big_endian);
  for (std::size_t f = 0; f < faces.size(); f += 3) {
    out += char(3);
    for (int k = 0; k < 3; ++k) out += bytes_of(std::int32_t(faces[f + k]), big_endian);
  }
  return out;
}

const std::vector<float> kTriangle{0, 0, 0, 1, 0, 0, 0, 1, 0};
constexpr const char* kAsciiBody = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

std::string mesh_error(const std::filesystem::path& path) {
  try {
    read_mesh(path.string());
  } catch (const MeshFileError& e) {
    return e.what();
  }
  return {};
}

TEST_F(MeshFile, ReadsPlyAsciiAndBinaryOfEitherByteOrder) {
  const std::pair<const char*, std::string> files[] = {
      {"ascii.ply", ply_header("ascii", 3, 1) + kAsciiBody},
      {"little.ply", binary_ply(kTriangle, {0, 1, 2})},
      {"big.ply", binary_ply(kTriangle, {0, 1, 2}, true)}};
  for (const auto& [name, content] : files) {
    std::ofstream(dir_ / name, std::ios::binary) << content;
    const TriangleMesh m = read_mesh((dir_ / name).string());
    EXPECT_EQ(m.triangle_count(), 1u) << name;
    const Box b = mesh_bounds(m);
    EXPECT_EQ(b.lo, (Vec3{0, 0, 0})) << name;
    EXPECT_EQ(b.hi, (Vec3{1, 1, 0})) << name;
  }
}

TEST_F(MeshFile, ScalarIsHeightOrTheNamedVertexProperty) {
  // Two triangles sharing an edge; a vertex property "temperature" (ASCII)
  // and, little-endian binary, the same as a float beside a uchar.
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nproperty float temperature\nelement face 2\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0 10\n1 0 0.5 20\n1 1 1 30\n0 1 2 40\n3 0 1 2\n3 0 2 3\n";
  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty uchar label\n"
      "property float x\nproperty float y\nproperty float z\nproperty float temperature\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
  const float vertices[4][4] = {{0, 0, 0, 10}, {1, 0, 0.5f, 20}, {1, 1, 1, 30}, {0, 1, 2, 40}};
  for (const auto& v : vertices) {
    binary += char(7);
    binary.append(reinterpret_cast<const char*>(v), sizeof v);
  }
  const std::int32_t faces[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (const auto& face : faces) {
    binary += char(3);
    binary.append(reinterpret_cast<const char*>(face), sizeof face);
  }
  for (const auto& [name, content] : {std::pair{"t_ascii.ply", ascii}, {"t_binary.ply", binary}}) {
    std::ofstream(dir_ / name, std::ios::binary) << content;
    for (const std::string property : {"", "temperature"}) {
      const TriangleMesh m = read_mesh((dir_ / name).string(), property);
      ASSERT_EQ(m.vertex_count(), 4u) << name;
      for (std::size_t v = 0; v < 4; ++v) {
        const float z = m.positions[3 * v + 2];
        // z names the file's vertex: 0, 0.5, 1, 2 hold 10, 20, 30, 40.
        const float expected = property.empty() ? z
                               : z == 0.0f      ? 10.0f
                               : z == 0.5f      ? 20.0f
                               : z == 1.0f      ? 30.0f
                                                : 40.0f;
        EXPECT_EQ(m.scalars[v], expected) << name << " " << property << " vertex " << v;
      }
    }
    try {
      read_mesh((dir_ / name).string(), "pressure");
      ADD_FAILURE();
    } catch (const MeshFileError& e) {
      EXPECT_NE(std::string(e.what()).find("no property 'pressure'"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find("temperature"), std::string::npos) << e.what();
    }
  }
  write_obj(dir_ / "t.obj", wavy_sheet(4));
  EXPECT_THROW(read_mesh((dir_ / "t.obj").string(), "temperature"), MeshFileError);
}

// Each of these files crashes Assimp or Embree (SIGSEGV, SIGABRT), is cut
// short silently, or ends in Assimp's words only when read unchecked: the
// loader refuses it, named, with what is wrong.
TEST_F(MeshFile, RefusesWhatCannotBeRenderedAndSaysWhy) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::string truncated = binary_ply(kTriangle, {0, 1, 2, 0, 2, 1});
  truncated.resize(truncated.size() - 7);  // inside the second face
  const std::pair<const char*, std::string> text_files[] = {
      {"nan.ply", ply_header("ascii", 3, 1) + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"},
      {"nan_binary.ply", binary_ply({0, 0, 0, nan, 0, 0, 0, 1, 0}, {0, 1, 2})},
      {"inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n"},
      {"index.ply", ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"},
      {"index_binary.ply", binary_ply(kTriangle, {0, 1, -3})},
      {"index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"},
      {"claims_faces.ply", ply_header("ascii", 3, 5) + kAsciiBody},
      {"claims_vertices.ply", ply_header("ascii", 1000000, 1) + kAsciiBody},
      {"claims_binary.ply", binary_ply(kTriangle, {0, 1, 2}, false, 200000000)},
      {"truncated.ply", truncated},
      {"no_faces.ply", ply_header("ascii", 3, 0) + "0 0 0\n1 0 0\n0 1 0\n"},
      {"lines.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n"},
      {"empty.obj", ""},
      // Three that made Assimp abort on an ai_assert (found by fuzzing).
      {"empty_face.ply", ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n0\n"},
      {"no_y.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float "
       "z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0\n"
       "1 0\n0 1\n3 0 1 2\n"},
      {"odd_magic.ply",
       "pLy\nformat ascii 1.0\nelement vertex 3\nproperty float x2property "
       "float y\n"},
      // Read as PLY by its content, whatever its name.
      {"ply_inside.dat", ply_header("ascii", 3, 5) + kAsciiBody},
      // Cut inside the header, and inside the last line of an ASCII body.
      {"cut_header.ply", ply_header("ascii", 3, 1).substr(0, 53)},
      {"cut_line.ply", ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1"}};
  const std::string cut_header = ply_header("ascii", 3, 1).substr(0, 53);
  const std::string cut_line = ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1";
  const std::pair<const char*, std::string> expected[] = {
      {"nan.ply", "vertex 1 of 3: coordinate x is not finite"},
      {"nan_binary.ply", "vertex 1 of 3: coordinate x is not finite"},
      {"inf.obj", "vertex 2 of mesh 0 has a coordinate that is not finite"},
      {"index.ply", "face 0 of 1: vertex index 7 is outside 0..2 (3 vertices declared)"},
      {"index_binary.ply", "face 0 of 1: vertex index -3 is outside 0..2"},
      {"index.obj", "vertex index out of range"},
      {"claims_faces.ply",
       "the file is truncated, or its header claims more than it holds: the header declares 5 "
       "face elements but the file ends after 1, at byte"},
      {"claims_vertices.ply", "declares 1000000 vertex elements but the file ends after 4"},
      {"claims_binary.ply",
       "declares 200000000 face elements of at least 1 bytes each, but "
       "only 13 bytes are left"},
      {"truncated.ply", "the file is truncated: it ends at byte " +
                            std::to_string(truncated.size()) + ", inside face 1 of 2"},
      {"cut_header.ply", "the file is truncated: it ends at byte " +
                             std::to_string(cut_header.size()) + ", inside header line"},
      {"cut_line.ply", "the file is truncated: it ends at byte " + std::to_string(cut_line.size()) +
                           ", inside face 0 of 1 (line"},
      {"no_faces.ply", "the header declares no faces: it holds no triangles"},
      {"lines.obj", "it holds no triangles"},
      {"empty.obj", "cannot read it: it is empty"},
      {"empty_face.ply", "face 0 of 1: a face of no vertices"},
      {"no_y.ply", "the vertex element has no property y"},
      {"odd_magic.ply", "header line 4: expected 'property TYPE NAME'"},
      {"ply_inside.dat", "declares 5 face elements but the file ends after 1"},
      {"missing.ply", "cannot read it: No such file or directory"},
      {"a_directory.obj", "cannot read it: it is a directory"}};
  for (const auto& [name, content] : text_files) {
    std::ofstream(dir_ / name, std::ios::binary) << content;
  }
  std::filesystem::create_directory(dir_ / "a_directory.obj");
  for (const auto& [name, why] : expected) {
    const std::filesystem::path path = dir_ / name;
    const std::string error = mesh_error(path);
    EXPECT_EQ(error.rfind("mesh file '" + path.string() + "': ", 0), 0u) << name << ": " << error;
    EXPECT_NE(error.find(why), std::string::npos) << name << ": " << error;
  }
}

// Found by fuzzing (tests/fuzz/mesh_fuzz.cpp): the scalar of every vertex of
// a planar mesh was NaN (0/0 over the flat axis of its bounds), and a flat
// axis at a float's limit widened to infinity. Both are finite now, and a mesh
// whose extent no float holds is refused.
TEST_F(MeshFile, EveryScalarAndTheDomainAreFiniteForAnyMeshRead) {
  const std::pair<const char*, std::string> files[] = {
      {"flat.ply", ply_header("ascii", 3, 1) + kAsciiBody},
      {"far_point.obj", "v 1e30 1e30 1e30\nv 1e30 1e30 1e30\nv 1e30 1e30 1e30\nf 1 2 3\n"},
      {"at_the_limit.obj",
       "v 3.4028234e38 0 0\nv 3.4028234e38 1e38 0\nv 3.4028234e38 0 1e38\nf 1 2 3\n"}};
  for (const auto& [name, content] : files) {
    std::ofstream(dir_ / name, std::ios::binary) << content;
    const TriangleMesh m = read_mesh((dir_ / name).string());
    ASSERT_EQ(m.scalars.size(), m.vertex_count()) << name;
    for (float s : m.scalars) EXPECT_TRUE(std::isfinite(s)) << name;
    const Box d = mesh_domain(m);
    for (auto axis : {&Vec3::x, &Vec3::y, &Vec3::z}) {
      EXPECT_TRUE(std::isfinite(d.lo.*axis) && std::isfinite(d.hi.*axis)) << name;
      EXPECT_LT(d.lo.*axis, d.hi.*axis) << name;
    }
  }
  std::ofstream(dir_ / "too_wide.obj") << "v -3e38 0 0\nv 3e38 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_NE(
      mesh_error(dir_ / "too_wide.obj").find("its coordinates along x span more than a float"),
      std::string::npos)
      << mesh_error(dir_ / "too_wide.obj");
}

// Found by fuzzing (tests/fuzz/mesh_fuzz.cpp): a strip of fewer than three
// indices made Assimp's triangulation abort (ai_assert), and one whose first
// list was not its indices made Assimp read out of bounds (SIGSEGV). Assimp
// 5.2 also keeps only the last triangle of every strip. Strips are refused,
// whatever they hold; an element of none is no strip.
TEST_F(MeshFile, TriangleStripsAreRefused) {
  const std::string vertices =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\n";
  const std::string strips = "element tristrips 1\nproperty list int int vertex_indices\n";
  const std::string body = "end_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n";
  const std::pair<const char*, std::string> refused[] = {
      {"strip.ply", vertices + strips + body + "4 0 1 2 3\n"},
      {"short_strip.ply", vertices + strips + body + "2 0 1\n"},
      {"first_list.ply", vertices +
                             "element tristrips 1\nproperty list uchar float extra\n"
                             "property list int int vertex_indices\n" +
                             body + "2 1e6 2e6 3 0 1 2\n"}};
  for (const auto& [name, content] : refused) {
    std::ofstream(dir_ / name, std::ios::binary) << content;
    const std::string error = mesh_error(dir_ / name);
    EXPECT_NE(error.find("declares 1 tristrips elements: triangle strips are not read"),
              std::string::npos)
        << name << ": " << error;
  }
  std::ofstream(dir_ / "no_strip.ply", std::ios::binary)
      << vertices + "element tristrips 0\nproperty list int int vertex_indices\n" +
             "element face 1\nproperty list uchar int vertex_indices\n" + body + "3 0 1 2\n";
  EXPECT_EQ(read_mesh((dir_ / "no_strip.ply").string()).triangle_count(), 1u);
}

// Found by fuzzing (tests/fuzz/mesh_fuzz.cpp): Assimp 5.2 ends a line at
// '\r' or '\n' and takes one '\n' after it for part of the same end. A valid
// binary file whose body starts with byte 0x0a lost that byte and was read
// one byte off (here an ai_assert abort); it now reads right. ASCII lines are
// checked as Assimp splits them: a blank line it does not fold away is an
// element with no values (Assimp read it as one and aborted), refused.
TEST_F(MeshFile, LinesAreSplitAsAssimpSplitsThem) {
  float first;  // little endian 0a 00 80 3f: the body's first byte is '\n'
  const std::uint32_t bits = 0x3f80000a;
  std::memcpy(&first, &bits, sizeof first);
  std::ofstream(dir_ / "newline_first.ply", std::ios::binary)
      << binary_ply({first, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 1, 2});
  const TriangleMesh m = read_mesh((dir_ / "newline_first.ply").string());
  ASSERT_EQ(m.triangle_count(), 1u);
  EXPECT_EQ(m.positions[3 * m.indices[0]], first);

  const std::string header = ply_header("ascii", 3, 1);  // ends "end_header\n"
  const std::string head = header.substr(0, header.size() - 1);
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::ofstream(dir_ / "one_blank.ply", std::ios::binary) << head + "\n\n" + body;
  EXPECT_EQ(read_mesh((dir_ / "one_blank.ply").string()).triangle_count(), 1u);
  const std::pair<const char*, std::string> refused[] = {
      {"crlf_then_blank.ply", head + "\r\n\n" + body},
      {"two_blank.ply", head + "\n\n\n" + body},
      {"space_line.ply", head + "\n0 0 0\n \n1 0 0\n0 1 0\n3 0 1 2\n"}};
  for (const auto& [name, content] : refused) {
    std::ofstream(dir_ / name, std::ios::binary) << content;
    const std::string error = mesh_error(dir_ / name);
    EXPECT_NE(error.find("fewer values than its properties declare"), std::string::npos)
        << name << ": " << error;
  }
}

// A brief fuzz: truncations and byte flips of valid PLY files, in the
// header or the body, are read or refused with MeshFileError; none may
// crash Assimp (which reads past a truncated body, follows bad indices and
// aborts on faces without vertices or vertices without y).
TEST_F(MeshFile, MangledPlyFilesAreRefusedNeverCrash) {
  const std::string seeds[] = {
      binary_ply({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, {0, 1, 2, 1, 3, 2}),
      binary_ply({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, {0, 1, 2, 1, 3, 2}, true),
      ply_header("ascii", 4, 2) +
          "0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n"
          "4 1 3 2 0\n"};
  std::mt19937 random(2024);
  const std::filesystem::path path = dir_ / "mangled.ply";
  int refused = 0;
  for (int round = 0; round < 3000; ++round) {
    std::string text = seeds[round % 3];
    const std::size_t header = text.find("end_header");
    switch (round % 3) {
      case 0:
        text.resize(random() % text.size());
        break;
      case 1:
        for (int k = 0; k < 1 + int(random() % 4); ++k)
          text[random() % text.size()] = char(random());
        break;
      default:
        text[random() % header] = "0123456789 \nxyz"[random() % 15];
    }
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
    try {
      read_mesh(path.string());
    } catch (const MeshFileError&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 1500);
}

TEST_F(MeshFile, WorkloadGeometryIsTheFilesDomainAndThePartition) {
  write_obj(dir_ / "sheet.obj", wavy_sheet(12));
  const auto spec = parse_workload("mesh:" + (dir_ / "sheet.obj").string());
  const Box domain = workload_domain(spec, kUnit);
  for (int p : {1, 3, 8}) {
    for (int r = 0; r < p; ++r) {
      const RankGeometry g = workload_geometry(spec, kUnit, p, 12, r);
      EXPECT_EQ(g.decomposition.domain().lo, domain.lo);
      EXPECT_EQ(g.decomposition.domain().hi, domain.hi);
      EXPECT_EQ(g.rank, r);
      const TriangleMesh part = build_workload(spec, Decomposition(p, 12, domain), r);
      EXPECT_EQ(g.triangles.positions, part.positions) << "P=" << p << " rank " << r;
      EXPECT_EQ(g.triangles.indices, part.indices) << "P=" << p << " rank " << r;
    }
  }
  // A synthetic workload: the unit box handed in, the triangles build_workload's.
  const RankGeometry g = workload_geometry(parse_workload("balanced"), kUnit, 2, 8, 1);
  EXPECT_EQ(g.decomposition.domain().hi, kUnit.hi);
  EXPECT_EQ(g.triangles.indices,
            build_workload(parse_workload("balanced"), Decomposition(2, 8, kUnit), 1).indices);
}

// The --cells check's estimate follows the real geometry: exactly the
// calibrated bytes of the triangles and vertices for the surface workloads
// (28 B per vertex, 136 B per triangle, render/workload.cpp), and for the
// isosurface, whose triangles it can only estimate, at least that for the
// densest block and not more than 1.6 times.
TEST(Workload, BytesFollowTheGeometryBuilt) {
  auto built_bytes = [](const TriangleMesh& m) {
    return 28.0 * double(m.vertex_count()) + 136.0 * double(m.triangle_count());
  };
  for (const char* name : {"balanced", "imbalanced", "slice"}) {
    const auto spec = parse_workload(name);
    for (int p : {1, 2, 3, 8}) {
      const Decomposition d(p, 24, kUnit);
      for (int r = 0; r < p; ++r) {
        EXPECT_NEAR(double(workload_bytes(spec, d, r)), built_bytes(build_workload(spec, d, r)), 1)
            << name << " P=" << p << " rank " << r;
      }
    }
  }
  const auto iso = parse_workload("isosurface");
  for (int p : {1, 8}) {
    const Decomposition d(p, 48, kUnit);
    double most_built = 0, most_estimated = 0;
    for (int r = 0; r < p; ++r) {
      most_built = std::max(most_built, built_bytes(build_workload(iso, d, r)));
      most_estimated = std::max(most_estimated, double(workload_bytes(iso, d, r)));
    }
    EXPECT_GE(most_estimated, most_built) << "P=" << p;
    EXPECT_LE(most_estimated, 1.6 * most_built) << "P=" << p;
  }
  EXPECT_EQ(workload_bytes(parse_workload("mesh:any.ply"), Decomposition(1, 8, kUnit), 0), 0u);
}

TEST(CameraSets, ParseAndName) {
  for (const char* name : {"cinema", "inverse-cinema", "surface"}) {
    EXPECT_EQ(to_string(parse_camera_set(name)), name);
  }
  try {
    parse_camera_set("orbit");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cinema, inverse-cinema, surface"), std::string::npos);
  }
}

TEST(CameraSets, SpiralFramesAndAngles) {
  const Box box{{-2, -1, 0}, {2, 1, 1}};
  const Vec3 centre{0, 0, 0.5f};
  for (int count : {1, 7, 20, 100}) {
    const auto cinema = make_views(CameraSetKind::cinema, count, box, 1024, 1024);
    const auto inverse = make_views(CameraSetKind::inverse_cinema, count, box, 1024, 1024);
    const auto surface = make_views(CameraSetKind::surface, count, box, 1024, 1024);
    ASSERT_EQ(cinema.size(), std::size_t(count));
    ASSERT_EQ(inverse.size(), std::size_t(count));
    ASSERT_EQ(surface.size(), std::size_t(count));
    double mean_z = 0;
    for (int i = 0; i < count; ++i) {
      for (const auto* set : {&cinema, &inverse, &surface}) {
        const View& v = (*set)[i];
        EXPECT_NEAR(length(v.camera.direction), 1.0f, 1e-5f);
        EXPECT_NEAR(length(v.camera.up), 1.0f, 1e-5f);
        EXPECT_NEAR(dot(v.camera.direction, v.camera.up), 0.0f, 1e-5f);
        EXPECT_GE(v.phi, 0.0f);
        EXPECT_LT(v.phi, 360.0f);
        EXPECT_GE(v.theta, 0.0f);
        EXPECT_LE(v.theta, 180.0f);
        EXPECT_GT(v.camera.fov_y_degrees, 0.0f);
        EXPECT_LT(v.camera.fov_y_degrees, 180.0f);
        EXPECT_EQ(v.phi, cinema[i].phi);
        EXPECT_EQ(v.theta, cinema[i].theta);
      }
      const Camera& c = cinema[i].camera;
      // Cinema cameras sit outside the box on the spiral direction theta and
      // phi name, looking at the centre (re-aimed a little to centre the
      // perspective projection).
      const Vec3 from_centre{c.position.x - centre.x, c.position.y - centre.y,
                             c.position.z - centre.z};
      const float distance = length(from_centre);
      EXPECT_GT(distance, length({2, 1, 0.5f}));
      const float th = cinema[i].theta * 3.14159265f / 180, ph = cinema[i].phi * 3.14159265f / 180;
      const Vec3 spiral{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)};
      EXPECT_NEAR(dot(from_centre, spiral) / distance, 1.0f, 1e-5f);
      EXPECT_LT(dot(c.direction, spiral), -0.98f);
      mean_z += spiral.z;
      // Inverse cinema: from the centre, looking out along the same direction.
      EXPECT_EQ(inverse[i].camera.position, centre);
      EXPECT_NEAR(dot(inverse[i].camera.direction, spiral), 1.0f, 1e-5f);
      // Surface: cinema positions, field of view shrunk in proportion to count.
      EXPECT_EQ(surface[i].camera.position, c.position);
      const float ratio = count > 10 ? 10.0f / count : 1.0f;
      EXPECT_NEAR(surface[i].camera.fov_y_degrees, c.fov_y_degrees * ratio, 1e-3f);
    }
    // The spiral covers the sphere evenly: no hemisphere is favoured.
    EXPECT_NEAR(mean_z / count, 0.0, 1e-6);
  }
}

// Where `p` lands in a `w` x `h` image of `camera`, in [-1, 1] on both
// axes inside the frame (y up), as PrimaryRays makes the rays; false if
// behind the eye.
bool project(const Camera& camera, int w, int h, const Vec3& p, double& x, double& y) {
  const double fx = camera.direction.x, fy = camera.direction.y, fz = camera.direction.z;
  const double ux0 = camera.up.x, uy0 = camera.up.y, uz0 = camera.up.z;
  double rx = fy * uz0 - fz * uy0, ry = fz * ux0 - fx * uz0, rz = fx * uy0 - fy * ux0;
  const double rn = std::sqrt(rx * rx + ry * ry + rz * rz);
  rx /= rn, ry /= rn, rz /= rn;
  const double ux = ry * fz - rz * fy, uy = rz * fx - rx * fz, uz = rx * fy - ry * fx;
  const double dx = p.x - camera.position.x, dy = p.y - camera.position.y,
               dz = p.z - camera.position.z;
  const double depth = dx * fx + dy * fy + dz * fz;
  if (depth <= 0) return false;
  const double t = std::tan(field_of_view_y(camera, w, h) * 0.5 * 3.14159265358979 / 180.0);
  x = (dx * rx + dy * ry + dz * rz) / depth / (t * double(w) / h);
  y = (dx * ux + dy * uy + dz * uz) / depth / t;
  return true;
}

TEST(CameraSets, CinemaAndSurfaceFrameTheWholeDomainAtAnyAspect) {
  const Box boxes[] = {kUnit, {{-2, -1, 0}, {2, 1, 1}}, {{0, 0, -5}, {0.1f, 0.1f, 5}}};
  for (const Box& box : boxes) {
    for (auto [w, h] : {std::pair{256, 256}, {320, 180}, {180, 320}}) {
      for (CameraSetKind kind : {CameraSetKind::cinema, CameraSetKind::surface}) {
        // Beyond 10 views the surface set narrows its field of view to
        // look at patches of the surface (paper §4.2.2): framing whole is
        // the promise up to 10.
        const std::vector<int> counts = kind == CameraSetKind::cinema
                                            ? std::vector<int>{1, 2, 7, 20, 100}
                                            : std::vector<int>{1, 3, 10};
        for (int count : counts) {
          // The views for any size, and those made for this size.
          for (const auto& views :
               {make_views(kind, count, box), make_views(kind, count, box, w, h)}) {
            for (const View& v : views) {
              for (int c = 0; c < 8; ++c) {
                const Vec3 p{(c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y,
                             (c & 4) ? box.hi.z : box.lo.z};
                double x = 0, y = 0;
                ASSERT_TRUE(project(v.camera, w, h, p, x, y));
                // Inside with a margin: not touching the frame either.
                EXPECT_LT(std::abs(x), 0.97) << to_string(kind) << " " << count << " " << w << "x"
                                             << h << " theta " << v.theta << " phi " << v.phi;
                EXPECT_LT(std::abs(y), 0.97) << to_string(kind) << " " << count << " " << w << "x"
                                             << h << " theta " << v.theta << " phi " << v.phi;
              }
            }
          }
        }
      }
    }
  }
}

TEST(CameraSets, RenderedDomainNeverTouchesTheFrame) {
  const Decomposition d(1, 4, kUnit);
  const Renderer renderer(build_workload(parse_workload("balanced"), d, 0));
  for (auto [w, h] : {std::pair{96, 96}, {160, 90}, {90, 160}}) {
    for (const View& view : make_views(CameraSetKind::cinema, 12, kUnit)) {
      Image image(ImageType::static_color, w, h);
      renderer.render(view, image);
      int x0 = w, x1 = -1, y0 = h, y1 = -1;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if (image.depth()[y * w + x] != kBackgroundDepth) {
            x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
          }
      EXPECT_TRUE(x0 > 0 && x1 < w - 1 && y0 > 0 && y1 < h - 1)
          << w << "x" << h << ": x " << x0 << ".." << x1 << " y " << y0 << ".." << y1;
      // ... and still fills a fair part of the shorter side.
      EXPECT_GT(
          std::max(double(x1 - x0 + 1) / std::min(w, h), double(y1 - y0 + 1) / std::min(w, h)),
          0.5);
    }
  }
}

TEST(CameraSets, ViewsForAnySizeRenderAsThoseMadeForTheSize) {
  const Decomposition d(1, 8, kUnit);
  const Renderer renderer(build_workload(parse_workload("isosurface"), d, 0));
  for (auto [w, h] : {std::pair{64, 64}, {96, 54}, {54, 96}}) {
    for (CameraSetKind kind :
         {CameraSetKind::cinema, CameraSetKind::inverse_cinema, CameraSetKind::surface}) {
      const auto any = make_views(kind, 4, kUnit), sized = make_views(kind, 4, kUnit, w, h);
      for (std::size_t i = 0; i < any.size(); ++i) {
        Image a(ImageType::static_color, w, h), b(ImageType::static_color, w, h);
        renderer.render(any[i], a);
        renderer.render(sized[i], b);
        EXPECT_TRUE(std::equal(a.plane(0).begin(), a.plane(0).end(), b.plane(0).begin()));
        EXPECT_TRUE(std::equal(a.depth().begin(), a.depth().end(), b.depth().begin()));
      }
    }
  }
}

TEST(CameraSets, UpStaysUprightNearThePoles) {
  // Many views: the first and last lie within a degree of the poles.
  const auto views = make_views(CameraSetKind::cinema, 20000, kUnit);
  for (const View& v : views) {
    const Camera& c = v.camera;
    ASSERT_NEAR(length(c.up), 1.0f, 1e-5f);
    ASSERT_NEAR(dot(c.up, c.direction), 0.0f, 1e-5f);
    // Image up is the view sphere's north along the meridian: world +z
    // is never below the image's horizon, at the poles as at the equator.
    const float th = v.theta * 3.14159265f / 180, ph = v.phi * 3.14159265f / 180;
    const Vec3 north{-std::cos(th) * std::cos(ph), -std::cos(th) * std::sin(ph), std::sin(th)};
    EXPECT_GT(dot(c.up, north), 0.9999f) << "theta " << v.theta;
    EXPECT_GE(c.up.z, 0.0f);
  }
  EXPECT_LT(views.front().theta, 1.0f);
  EXPECT_GT(views.back().theta, 179.0f);
}

TEST(ColourMap, NamesTablesAndIndexing) {
  for (const char* name : {"viridis", "inferno", "cividis", "cool-warm", "greyscale"})
    EXPECT_EQ(to_string(parse_colour_map(name)), name);
  try {
    parse_colour_map("jet");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("viridis, inferno, cividis, cool-warm, greyscale"),
              std::string::npos);
  }
  // The published end points (matplotlib's tables).
  EXPECT_NEAR(colour_at(ColourMap::viridis, 0)[0], 0.267004f, 1e-6f);
  EXPECT_NEAR(colour_at(ColourMap::viridis, 1)[1], 0.906157f, 1e-6f);
  EXPECT_NEAR(colour_at(ColourMap::greyscale, 1)[2], 1.0f, 1e-6f);
  EXPECT_EQ(colour_index(-1.0f), 0);
  EXPECT_EQ(colour_index(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(colour_index(0.5f), 128);
  EXPECT_EQ(colour_index(2.0f), 255);
  // Sequential maps get lighter all the way (Rec. 709 luma of the sRGB values).
  for (ColourMap m :
       {ColourMap::viridis, ColourMap::inferno, ColourMap::cividis, ColourMap::greyscale}) {
    const auto* t = colour_table(m);
    for (int i = 1; i < kColourMapEntries; ++i) {
      const auto luma = [](const std::array<float, 3>& c) {
        return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2];
      };
      EXPECT_GE(luma(t[i]), luma(t[i - 1]) - 1e-3f) << to_string(m) << " " << i;
    }
  }
}

TEST(Renderer, ScalarColouringFollowsTheMapAndRange) {
  // One quad facing the camera, scalar 0 on the left and 1 on the right.
  TriangleMesh quad;
  quad.positions = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
  quad.indices = {0, 1, 2, 0, 2, 3};
  quad.scalars = {0, 1, 1, 0};
  const Renderer renderer(quad);
  View view;
  view.camera = {{0, 0, 3}, {0, 0, -1}, {0, 1, 0}, 60.0f};
  const int w = 64, h = 64;
  for (ColourMap map : {ColourMap::viridis, ColourMap::cool_warm}) {
    Image flat(ImageType::static_color, w, h), coloured(ImageType::static_color, w, h),
        narrow(ImageType::static_color, w, h);
    renderer.render(view, flat);
    renderer.render(view, coloured, {.enabled = true, .lo = 0, .hi = 1, .map = map});
    renderer.render(view, narrow, {.enabled = true, .lo = 0.4f, .hi = 0.6f, .map = map});
    const auto channel = [](std::uint32_t rgba, int k) { return int((rgba >> (8 * k)) & 0xFF); };
    const std::size_t row = std::size_t(h / 2) * w;
    // The flat image is the base colour, the coloured one the map, shaded alike.
    for (int x : {16, 24, 32, 40, 48}) {
      const std::uint32_t rgba = coloured.plane(0)[row + x];
      ASSERT_NE(coloured.depth()[row + x], kBackgroundDepth);
      // The scalar under the pixel centre, from the ray's hit on the plane,
      // and the Lambert shade of that ray (ambient 0.15, diffuse 0.85).
      const double tan_half = std::tan(30.0 * 3.14159265358979 / 180.0);
      const double a = (2.0 * (x + 0.5) / w - 1.0) * tan_half;
      const double b = (1.0 - 2.0 * (h / 2 + 0.5) / h) * tan_half;
      const double s = 0.5 * (a * 3.0 + 1.0);
      const double shade = 0.15 + 0.85 / std::sqrt(1.0 + a * a + b * b);
      const auto expected = colour_at(map, float(s));
      const float base[3] = {0.90f, 0.72f, 0.45f};  // the renderer's one colour
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(channel(rgba, k), expected[k] * shade * 255.0, 1.5) << x << " " << k;
        EXPECT_NEAR(channel(flat.plane(0)[row + x], k), base[k] * shade * 255.0, 1.5);
      }
    }
    // A narrower range saturates: both ends take the map's end colours.
    const auto first = colour_at(map, 0.0f), last = colour_at(map, 1.0f);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(channel(narrow.plane(0)[row + 16], k), first[k] * 255.0f, 10.0f);
      EXPECT_NEAR(channel(narrow.plane(0)[row + 48], k), last[k] * 255.0f, 10.0f);
    }
  }
}

TEST(Renderer, StaticImageHitsGeometry) {
  const Decomposition d(1, 8, kUnit);
  const Renderer renderer(build_workload(parse_workload("imbalanced"), d, 0));
  const auto views = make_views(CameraSetKind::cinema, 3, kUnit, 64, 64);
  Image image(ImageType::static_color, 64, 64);
  renderer.render(views[1], image);
  const std::size_t hits = hit_pixels(image);
  EXPECT_GT(hits, std::size_t(64 * 64 / 3));
  EXPECT_LT(hits, std::size_t(64 * 64));
  const Vec3 eye = views[1].camera.position;
  auto clamp01 = [](float a) { return std::clamp(a, 0.0f, 1.0f); };
  const float nearest =
      length({eye.x - clamp01(eye.x), eye.y - clamp01(eye.y), eye.z - clamp01(eye.z)});
  for (std::size_t p = 0; p < image.pixels(); ++p) {
    const float z = image.depth()[p];
    const std::uint32_t rgba = image.plane(0)[p];
    if (z == kBackgroundDepth) {
      EXPECT_EQ(rgba, 0u);
    } else {
      EXPECT_EQ(rgba >> 24, 0xFFu);  // opaque
      EXPECT_NE(rgba & 0xFFFFFFu, 0u);
      EXPECT_GT(z, 0.0f);
      EXPECT_LT(z, 2.0f * length(eye));
      EXPECT_GE(z, nearest * (1 - 1e-5f));
    }
  }
}

TEST(Renderer, ExplorableCarriesScalarAndUnitNormal) {
  const Decomposition d(1, 8, kUnit);
  const TriangleMesh mesh = build_workload(parse_workload("imbalanced"), d, 0);
  const auto [lo, hi] = std::minmax_element(mesh.scalars.begin(), mesh.scalars.end());
  const Renderer renderer(mesh);
  const View view = make_views(CameraSetKind::cinema, 5, kUnit, 48, 32)[2];
  Image image(ImageType::explorable, 48, 32);
  renderer.render(view, image);
  ASSERT_GT(hit_pixels(image), 0u);
  for (std::size_t p = 0; p < image.pixels(); ++p) {
    if (image.depth()[p] == kBackgroundDepth) continue;
    const float s = std::bit_cast<float>(image.plane(0)[p]);
    EXPECT_GE(s, *lo - 1e-6f);
    EXPECT_LE(s, *hi + 1e-6f);
    const Vec3 n = decode_octahedral(
        {std::bit_cast<float>(image.plane(1)[p]), std::bit_cast<float>(image.plane(2)[p])});
    EXPECT_NEAR(length(n), 1.0f, 1e-5f);
    // A cube face normal, turned towards the camera.
    EXPECT_NEAR(std::max({std::abs(n.x), std::abs(n.y), std::abs(n.z)}), 1.0f, 1e-5f);
    EXPECT_LT(dot(n, view.camera.direction), 0.0f);
  }
}

TEST(NormalEncoding, RoundTrips) {
  for (int i = 0; i < 200; ++i) {
    const float z = 1.0f - (2.0f * i + 1.0f) / 200, r = std::sqrt(1 - z * z), a = 2.39996f * i;
    const Vec3 n{r * std::cos(a), r * std::sin(a), z};
    const Octahedral e = encode_octahedral(n);
    EXPECT_LE(std::abs(e.u), 1.0f);
    EXPECT_LE(std::abs(e.v), 1.0f);
    // The upper hemisphere maps inside the diamond, the lower one outside it.
    EXPECT_EQ(std::abs(e.u) + std::abs(e.v) <= 1.0f + 1e-6f, z >= 0) << z;
    const Vec3 back = decode_octahedral(e);
    EXPECT_NEAR(dot(back, n), 1.0f, 1e-5f);
  }
}

/// Renders every view in an arena of `threads` threads, building the BVH
/// there too, as the contract asks.
std::vector<Image> render_in_arena(int threads, const TriangleMesh& mesh, ImageType type,
                                   const std::vector<View>& views, int w, int h) {
  std::vector<Image> images;
  tbb::task_arena arena(threads);
  arena.execute([&] {
    const Renderer renderer(mesh);
    for (const View& v : views) {
      Image image(type, w, h);
      renderer.render(v, image);
      images.push_back(std::move(image));
    }
  });
  return images;
}

TEST(Renderer, BitIdenticalForAnyThreadCount) {
  const Decomposition d(1, 32, kUnit);
  const TriangleMesh mesh = build_workload(parse_workload("isosurface"), d, 0);
  ASSERT_GT(mesh.triangle_count(), 1000u);
  const auto views = make_views(CameraSetKind::cinema, 4, kUnit, 173, 131);  // odd: edge packets
  for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
    const auto one = render_in_arena(1, mesh, type, views, 173, 131);
    const auto two = render_in_arena(2, mesh, type, views, 173, 131);
    for (std::size_t i = 0; i < views.size(); ++i) {
      EXPECT_GT(hit_pixels(one[i]), 0u);
      EXPECT_TRUE(one[i] == two[i]) << "view " << i;
    }
  }
}

TEST(Renderer, NoCracksAlongTriangleEdges) {
  // Face-on view of the cube's top (8x8 cells) through 31x31 pixels 1/32
  // apart: every 4th row and column of rays passes within rounding of a grid
  // line, and the anti-diagonal through the cells' split diagonals. Every ray
  // must hit.
  const int n = 31;
  const float tan_half = 31.0f / 64.0f;
  const Renderer renderer(
      build_workload(parse_workload("balanced"), Decomposition(1, 8, kUnit), 0));
  View view;
  view.camera = {
      {0.5f, 0.5f, 2.0f}, {0, 0, -1}, {0, 1, 0}, 2 * std::atan(tan_half) * 180 / 3.14159265f};
  Image image(ImageType::explorable, n, n);
  renderer.render(view, image);
  EXPECT_EQ(hit_pixels(image), image.pixels());
  for (std::size_t p = 0; p < image.pixels(); ++p) {
    // Distance along the unit ray to the plane z = 1, one unit below the eye.
    const float sx = (2 * ((p % n) + 0.5f) / n - 1) * tan_half;
    const float sy = (2 * ((p / n) + 0.5f) / n - 1) * tan_half;
    EXPECT_NEAR(image.depth()[p], std::sqrt(1 + sx * sx + sy * sy), 1e-5f);
    EXPECT_EQ(std::bit_cast<float>(image.plane(1)[p]), 0.0f);  // normal (0,0,1): u = v = 0
  }
}

// The nearer of two fragments, as the composite keeps it
// (composite/pixel_kernels.hpp): the smaller depth, then the smaller payload
// words in plane order.
bool nearer(const Image& a, const Image& b, std::size_t p) {
  if (a.depth()[p] != b.depth()[p]) return a.depth()[p] < b.depth()[p];
  for (int k = 0; k < a.planes(); ++k) {
    if (a.plane(k)[p] != b.plane(k)[p]) return a.plane(k)[p] < b.plane(k)[p];
  }
  return false;
}

// Rendering each rank's piece and keeping the nearer fragment gives the
// one-rank image bit for bit, for every split. Which of Embree's traversals
// (a packet, or one ray) meets a triangle depends on the BVH, hence on the
// split, and a ray through an edge two triangles share may hit both at one
// depth: the renderer must make neither matter (render/renderer.cpp). The
// views are ones of a sweep of 200 at 2, 3, 4 and 8 ranks where a renderer
// without the robust test had a crack in one BVH only (48 and 136, 3 ranks)
// and one without the ordering filter a tie decided by the BVH (81, 3 and 4
// ranks); plus an isosurface.
TEST(Renderer, TheNearestFragmentOfEverySplitIsTheWholeScenesRender) {
  const ScalarColouring colouring{.enabled = true, .lo = 0, .hi = 1};
  struct Case {
    const char* workload;
    int size, cells, set;
    std::vector<int> views;
  };
  for (const Case& c : {Case{"imbalanced", 256, 64, 200, {48, 81, 136}},
                        Case{"isosurface", 160, 12, 6, {0, 1, 2, 3, 4, 5}}}) {
    const auto spec = parse_workload(c.workload);
    const auto views = make_views(CameraSetKind::cinema, c.set, kUnit, c.size, c.size);
    const Renderer whole(build_workload(spec, Decomposition(1, c.cells, kUnit), 0));
    for (int ranks : {2, 3, 4, 8}) {
      const Decomposition d(ranks, c.cells, kUnit);
      std::vector<std::unique_ptr<Renderer>> parts;
      for (int r = 0; r < ranks; ++r)
        parts.push_back(std::make_unique<Renderer>(build_workload(spec, d, r)));
      for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
        for (int v : c.views) {
          Image expected(type, c.size, c.size), composite(type, c.size, c.size);
          whole.render(views[v], expected, colouring);
          for (const auto& part : parts) {
            Image piece(type, c.size, c.size);
            part->render(views[v], piece, colouring);
            for (std::size_t p = 0; p < piece.pixels(); ++p) {
              if (!nearer(piece, composite, p)) continue;
              composite.depth()[p] = piece.depth()[p];
              for (int k = 0; k < piece.planes(); ++k) composite.plane(k)[p] = piece.plane(k)[p];
            }
          }
          std::size_t differ = 0;
          for (std::size_t p = 0; p < expected.pixels(); ++p)
            differ += nearer(expected, composite, p) || nearer(composite, expected, p);
          EXPECT_EQ(differ, 0u) << c.workload << ", " << ranks << " ranks, " << to_string(type)
                                << ", view " << v;
          EXPECT_GT(hit_pixels(expected), expected.pixels() / 10);
        }
      }
    }
  }
}

// The footprint holds every pixel whose ray meets the box (in double
// precision, slab test, t > 0), for boxes in front of, behind, around and
// across the plane of eyes looking every way: brute force over the pixels.
TEST(PrimaryRays, TheFootprintHoldsEveryPixelWhoseRayMeetsTheBox) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> coord(-1, 1), size(0.01f, 0.8f), fov(20, 120);
  const int w = 41, h = 29;
  int behind = 0, crossing = 0, hit_boxes = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    Vec3 dir{coord(rng), coord(rng), coord(rng)};
    const float n = std::sqrt(dir.x * dir.x + dir.y * dir.y + dir.z * dir.z);
    if (n < 0.1f) continue;
    dir = {dir.x / n, dir.y / n, dir.z / n};
    // Any unit vector orthogonal to dir.
    Vec3 up = std::abs(dir.z) < 0.9f ? Vec3{-dir.y, dir.x, 0} : Vec3{0, -dir.z, dir.y};
    const float m = std::sqrt(up.x * up.x + up.y * up.y + up.z * up.z);
    up = {up.x / m, up.y / m, up.z / m};
    const Camera camera{{0, 0, 0}, dir, up, fov(rng)};
    const float lo[3] = {coord(rng), coord(rng), coord(rng)};
    const float hi[3] = {lo[0] + size(rng), lo[1] + size(rng), lo[2] + size(rng)};
    const PrimaryRays rays(camera, w, h);
    const PrimaryRays::Rect f = rays.footprint(lo, hi);
    // The rays as the renderer makes them, in double.
    const double fx = dir.x, fy = dir.y, fz = dir.z;
    const double rx = fy * up.z - fz * up.y, ry = fz * up.x - fx * up.z, rz = fx * up.y - fy * up.x;
    const double ux = ry * fz - rz * fy, uy = rz * fx - rx * fz, uz = rx * fy - ry * fx;
    const double t = std::tan(camera.fov_y_degrees * 0.5 * 3.14159265358979 / 180.0);
    bool any_hit = false;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const double a = (2.0 * (x + 0.5) / w - 1.0) * t * double(w) / h;
        const double b = (1.0 - 2.0 * (y + 0.5) / h) * t;
        const double d[3] = {fx + a * rx + b * ux, fy + a * ry + b * uy, fz + a * rz + b * uz};
        double t0 = 0, t1 = 1e300;
        for (int k = 0; k < 3; ++k) {
          const double ta = lo[k] / d[k], tb = hi[k] / d[k];
          t0 = std::max(t0, std::min(ta, tb));
          t1 = std::min(t1, std::max(ta, tb));
        }
        if (t0 > t1) continue;
        any_hit = true;
        EXPECT_TRUE(x >= f.x0 && x < f.x1 && y >= f.y0 && y < f.y1)
            << "trial " << trial << ": pixel " << x << "," << y << " outside [" << f.x0 << ","
            << f.x1 << ")x[" << f.y0 << "," << f.y1 << ")";
      }
    }
    hit_boxes += any_hit;
    bool all_behind = true, some_behind = false;
    for (int c = 0; c < 8; ++c) {
      const double z = ((c & 1) ? hi[0] : lo[0]) * fx + ((c & 2) ? hi[1] : lo[1]) * fy +
                       ((c & 4) ? hi[2] : lo[2]) * fz;
      all_behind &= z < 0;
      some_behind |= z < 0;
    }
    if (all_behind) {
      ++behind;
      EXPECT_EQ(f.x1 - f.x0, 0) << "a box behind the eye has pixels";
    } else if (some_behind) {
      ++crossing;
    }
  }
  // The cases the test is for did occur.
  EXPECT_GT(behind, 200);
  EXPECT_GT(crossing, 200);
  EXPECT_GT(hit_boxes, 500);
}

TEST(Renderer, FootprintCullingChangesNoPixel) {
  // Each block's image traced only inside its footprint against every pixel
  // traced: bit for bit, for blocks seen from outside (cinema), from within
  // the domain (inverse-cinema: box corners behind the eye) and close up.
  const int w = 97, h = 61;  // odd: footprints end inside packets
  // imbalanced: the domain's outer faces, which inverse-cinema's eye at the
  // centre sees from within, some blocks wholly behind it and some across its plane.
  for (const char* workload : {"isosurface", "imbalanced"})
    for (int ranks : {8, 27}) {
      const auto spec = parse_workload(workload);
      const Decomposition d(ranks, 24, kUnit);
      for (int r : {0, ranks / 2, ranks - 1}) {
        Renderer renderer(build_workload(spec, d, r));
        for (CameraSetKind set :
             {CameraSetKind::cinema, CameraSetKind::inverse_cinema, CameraSetKind::surface}) {
          for (const View& view : make_views(set, 8, kUnit, w, h)) {
            for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
              Image culled(type, w, h), every(type, w, h);
              renderer.set_footprint_culling(true);
              renderer.render(view, culled);
              renderer.set_footprint_culling(false);
              renderer.render(view, every);
              EXPECT_TRUE(culled == every) << workload << ", " << ranks << " ranks, block " << r;
            }
          }
        }
      }
    }
}

// One image reused for view after view, as the ImagePool reuses them, holds
// exactly what a fresh image would: reset() clears only written(), and a
// render into an image it did not reset clears what that image held. written()
// bounds every pixel that is not background, and is the traced tiles only.
TEST(Renderer, AReusedImageHoldsWhatAFreshOneWould) {
  const int w = 97, h = 61;
  const Decomposition d(27, 24, kUnit);
  for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
    for (int r : {0, 13}) {
      const Renderer renderer(build_workload(parse_workload("imbalanced"), d, r));
      Image reset_each(type, w, h), rendered_over(type, w, h), scribbled(type, w, h);
      int partial = 0;
      for (CameraSetKind set : {CameraSetKind::cinema, CameraSetKind::inverse_cinema}) {
        for (const View& view : make_views(set, 10, kUnit, w, h)) {
          Image fresh(type, w, h);
          renderer.render(view, fresh);
          reset_each.reset(type, w, h);
          renderer.render(view, reset_each);
          renderer.render(view, rendered_over);        // over the previous view's pixels
          std::ranges::fill(scribbled.depth(), 1.0f);  // written() is now the whole image
          std::ranges::fill(scribbled.plane(0), 7u);
          renderer.render(view, scribbled);
          EXPECT_TRUE(reset_each == fresh) << "block " << r;
          EXPECT_TRUE(rendered_over == fresh) << "block " << r;
          EXPECT_TRUE(scribbled == fresh) << "block " << r;
          const PixelRect box = fresh.written();
          partial += !box.contains({0, 0, w, h});
          for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
              if (std::as_const(fresh).depth()[std::size_t(y) * w + x] == kBackgroundDepth)
                continue;
              EXPECT_TRUE(box.contains({x, y, x + 1, y + 1})) << x << "," << y;
            }
          }
        }
      }
      EXPECT_GT(partial, 0) << "no view left part of the image unwritten";
    }
  }
}

// What compositing reads of a sub-image: the bands of rows it was drawn in,
// each over its rows' hits' columns. They hold every hit, lie inside
// written(), and on a silhouette that covers part of each row are fewer
// pixels than the footprint's rectangle.
TEST(Renderer, DrawnBandsHoldEveryHitInFewerPixelsThanTheRectangle) {
  const int w = 160, h = 130;
  const Decomposition d(8, 24, kUnit);
  std::size_t drawn = 0, rectangles = 0;
  for (int r : {0, 5}) {
    const Renderer renderer(build_workload(parse_workload("isosurface"), d, r));
    for (const View& view : make_views(CameraSetKind::cinema, 6, kUnit, w, h)) {
      Image image(ImageType::static_color, w, h);
      renderer.render(view, image);
      const PixelRect box = image.written();
      int below = 0;
      for (const PixelRect& band : image.drawn()) {
        EXPECT_TRUE(box.contains(band));
        EXPECT_GE(band.y0, below);
        below = band.y1;
      }
      EXPECT_LE(image.drawn().size(), std::size_t(kMaxDrawnBands));
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          if (std::as_const(image).depth()[std::size_t(y) * w + x] == kBackgroundDepth) continue;
          const bool inside = std::ranges::any_of(image.drawn(), [&](const PixelRect& b) {
            return b.contains({x, y, x + 1, y + 1});
          });
          EXPECT_TRUE(inside) << x << "," << y;
        }
      }
      drawn += image.drawn_pixels();
      rectangles += std::size_t(box.x1 - box.x0) * std::size_t(std::max(0, box.y1 - box.y0));
      // reset() clears what drawn() bounds: the image is background again.
      image.reset(ImageType::static_color, w, h);
      EXPECT_TRUE(image == Image(ImageType::static_color, w, h));
    }
  }
  EXPECT_GT(rectangles, 0u);
  EXPECT_LT(drawn, rectangles);
}

TEST(Image, BandsOfRowsMergeGroupsAndBackgroundOutsideChecksThem) {
  std::vector<int> x0(200, 10), x1(200, 20);
  for (int y = 0; y < 50; ++y) x1[y] = 0;  // empty rows
  x0[120] = 3;                             // one wider row
  const std::vector<PixelRect> bands = bands_of_rows(x0, x1);
  ASSERT_LE(bands.size(), std::size_t(kMaxDrawnBands));
  EXPECT_EQ(bands.front().y0, 50);
  EXPECT_EQ(bands.back().y1, 200);
  for (int y = 50; y < 200; ++y) {
    const bool inside = std::ranges::any_of(bands, [&](const PixelRect& b) {
      return b.contains({x0[y], y, x1[y], y + 1});
    });
    EXPECT_TRUE(inside) << y;
  }
  EXPECT_LE(bands.size(), 3u);  // groups with the same columns merge
  Image image(ImageType::static_color, 30, 200);
  image.background_outside({0, 0, 30, 200}, bands);
  EXPECT_EQ(image.drawn().size(), bands.size());
  const PixelRect overlapping[] = {{0, 0, 5, 10}, {0, 5, 5, 12}};
  EXPECT_THROW(image.background_outside({0, 0, 30, 200}, overlapping), std::invalid_argument);
  const PixelRect outside[] = {{0, 0, 40, 10}};
  EXPECT_THROW(image.background_outside({0, 0, 30, 200}, outside), std::invalid_argument);
  const Image any = Image::for_overwrite(ImageType::explorable, 7, 5);
  EXPECT_EQ(any.pixels(), 35u);
  EXPECT_EQ(any.written(), (PixelRect{0, 0, 7, 5}));
}

// render_sample traces render()'s own packets: every one at stride 1 (the
// same hits as the image has), otherwise whole tiles, about one in `stride`
// of those render() traces (all of them when there are fewer than 4 x stride).
TEST(Renderer, RenderSampleTracesAShareOfRendersOwnTiles) {
  const int w = 256, h = 192;  // whole 16x16 tiles
  const auto spec = parse_workload("isosurface");
  const Decomposition d(8, 24, kUnit);
  const Renderer renderer(build_workload(spec, d, 3));
  int traced_views = 0, strided_views = 0;
  for (const View& view : make_views(CameraSetKind::cinema, 6, kUnit, w, h)) {
    Image image(ImageType::static_color, w, h), scratch(ImageType::static_color, w, h);
    renderer.render(view, image);
    const auto [first, last] = image.written_span();
    const auto active = std::count_if(image.depth().begin(), image.depth().end(),
                                      [](float z) { return z != kBackgroundDepth; });
    const RenderSample all = renderer.render_sample(view, scratch, 1);
    EXPECT_EQ(all.sampled_hits, active);
    // The span the compositor reads, and where it starts, are render()'s.
    EXPECT_EQ(all.written_pixels, std::int64_t(last - first));
    EXPECT_EQ(all.written_first, std::int64_t(first));
    EXPECT_EQ(all.sampled_pixels, all.tile_pixels);
    EXPECT_EQ(all.tile_pixels % (16 * 16), 0);
    EXPECT_LE(all.tile_pixels, std::int64_t(w) * h);
    traced_views += all.tile_pixels > 0;
    const std::int64_t tiles = all.tile_pixels / (16 * 16);
    for (int stride : {2, 4, 8, 16}) {
      const RenderSample some = renderer.render_sample(view, scratch, stride);
      EXPECT_EQ(some.tile_pixels, all.tile_pixels);
      EXPECT_EQ(some.sampled_pixels % (16 * 16), 0) << "whole tiles";
      EXPECT_LE(some.sampled_hits, all.sampled_hits);
      if (tiles < 4 * stride) {
        EXPECT_EQ(some.sampled_pixels, all.tile_pixels) << "stride " << stride;
        continue;
      }
      ++strided_views;
      // A staggered lattice over a rectangle of tiles: one in `stride`,
      // give or take a row of them.
      EXPECT_GE(some.sampled_pixels * stride * 2, all.tile_pixels) << "stride " << stride;
      EXPECT_LE(some.sampled_pixels * stride, all.tile_pixels * 2) << "stride " << stride;
    }
  }
  EXPECT_GT(traced_views, 0);
  EXPECT_GT(strided_views, 0);
  Image scratch(ImageType::static_color, w, h);
  const View view = make_views(CameraSetKind::cinema, 1, kUnit, w, h).front();
  for (int bad : {0, 3, 32, -1}) {
    EXPECT_THROW(renderer.render_sample(view, scratch, bad), std::invalid_argument);
  }
}

}  // namespace
}  // namespace cinesched

namespace cinesched {
namespace {

// The accessors a host reads callback images with: bytes in R, G, B, A
// order whatever the machine's byte order, rows from the top.
TEST(Image, RgbaAccessorsSpellOutThePackedColour) {
  Image image(ImageType::static_color, 3, 2);
  image.plane(0)[1 * 3 + 2] = 0x80402010u;  // (x 2, y 1)
  EXPECT_EQ(image.rgba(2, 1), (std::array<std::uint8_t, 4>{0x10, 0x20, 0x40, 0x80}));
  EXPECT_EQ(image.rgba(0, 0), (std::array<std::uint8_t, 4>{0, 0, 0, 0}));
  const std::vector<std::uint8_t> all = image.rgba();
  ASSERT_EQ(all.size(), std::size_t(4 * 6));
  EXPECT_EQ(std::vector<std::uint8_t>(all.begin() + 20, all.end()),
            (std::vector<std::uint8_t>{0x10, 0x20, 0x40, 0x80}));
  Image explorable(ImageType::explorable, 2, 2);
  explorable.plane(0)[3] = std::bit_cast<std::uint32_t>(0.25f);
  EXPECT_EQ(explorable.scalar(1, 1), 0.25f);
  EXPECT_EQ(explorable.scalar(0, 0), 0.0f);
}

}  // namespace
}  // namespace cinesched
