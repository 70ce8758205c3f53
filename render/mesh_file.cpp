#include "render/mesh_file.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "render/ply_check.hpp"

namespace cinesched {

namespace {

// The file's bytes, mapped read-only for as long as this lives.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error(std::strerror(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0) throw std::runtime_error(std::strerror(errno));
    if (S_ISDIR(st.st_mode)) throw std::runtime_error("it is a directory");
    if (!S_ISREG(st.st_mode)) throw std::runtime_error("it is not a regular file");
    if (st.st_size == 0) throw std::runtime_error("it is empty");
    size_ = std::size_t(st.st_size);
    data_ = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (data_ == MAP_FAILED) throw std::runtime_error(std::strerror(errno));
    ::madvise(data_, size_, MADV_SEQUENTIAL);
  }
  ~MappedFile() {
    if (data_ != MAP_FAILED) ::munmap(data_, size_);
    if (fd_ >= 0) ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::string_view bytes() const { return {static_cast<const char*>(data_), size_}; }

 private:
  int fd_ = -1;
  void* data_ = MAP_FAILED;
  std::size_t size_ = 0;
};

// Why Assimp's triangles of `scene` cannot be rendered, or "", with them
// appended to `mesh`.
std::string take_triangles(const aiScene& scene, TriangleMesh& mesh) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* in = scene.mMeshes[m];
    // After aiProcess_SortByPType a mesh holds one primitive type: points
    // and lines carry no surface to render.
    if (!(in->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    if (mesh.vertex_count() + in->mNumVertices > std::numeric_limits<std::uint32_t>::max()) {
      return "more than 2^32 vertices";
    }
    const auto base = std::uint32_t(mesh.vertex_count());
    for (unsigned v = 0; v < in->mNumVertices; ++v) {
      const aiVector3D& p = in->mVertices[v];
      // A NaN would reach Embree (which aborts on it) and the partition's
      // float-to-int cell index (undefined behaviour).
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        return "vertex " + std::to_string(v) + " of mesh " + std::to_string(m) +
               " has a coordinate that is not finite";
      }
      mesh.positions.insert(mesh.positions.end(), {p.x, p.y, p.z});
    }
    for (unsigned f = 0; f < in->mNumFaces; ++f) {
      const aiFace& face = in->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (unsigned k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= in->mNumVertices) {
          return "face " + std::to_string(f) + " of mesh " + std::to_string(m) + " names vertex " +
                 std::to_string(face.mIndices[k]) + " of " + std::to_string(in->mNumVertices);
        }
        mesh.indices.push_back(base + face.mIndices[k]);
      }
    }
  }
  if (mesh.indices.empty()) return "it holds no triangles (points and lines are not rendered)";
  return {};
}

}  // namespace

TriangleMesh read_mesh(const std::string& path, const std::string& colour_by) {
  auto error = [&](const std::string& why) {
    return MeshFileError("mesh file '" + path + "': " + why);
  };
  Assimp::Importer importer;
  const unsigned steps = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_SortByPType | aiProcess_PreTransformVertices;
  const aiScene* scene = nullptr;
  std::optional<PlyVertexProperty> property;  // the file's, in its vertex order
  {
    std::optional<MappedFile> file;
    try {
      file.emplace(path);
    } catch (const std::runtime_error& e) {
      throw error(std::string("cannot read it: ") + e.what());
    }
    if (looks_like_ply(file->bytes())) {
      std::string copy;  // only where Assimp would misread the file itself
      const std::string_view bytes = ply_for_assimp(file->bytes(), copy);
      if (std::string why = ply_problem(bytes); !why.empty()) throw error(why);
      if (!colour_by.empty()) {
        try {
          property = ply_vertex_property(bytes, colour_by);
        } catch (const std::runtime_error& e) {
          throw error(e.what());
        }
      }
      // From the bytes just checked: the file is read once, and is the one checked.
      scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), steps, "ply");
    } else {
      if (!colour_by.empty())
        throw error("only PLY files carry per-vertex properties to colour by; this is no PLY file");
      file.reset();
      scene = importer.ReadFile(path, steps);
    }
  }
  if (scene == nullptr) {
    throw error(std::string("Assimp cannot read it: ") + importer.GetErrorString());
  }
  TriangleMesh mesh;
  if (std::string why = take_triangles(*scene, mesh); !why.empty()) throw error(why);
  const Box bounds = mesh_bounds(mesh);
  for (auto [axis, name] : {std::pair{&Vec3::x, "x"}, {&Vec3::y, "y"}, {&Vec3::z, "z"}}) {
    // Rays, cameras and cells are floats: an extent beyond a float's range
    // (coordinates of +-3e38) would make every one of them infinite or NaN.
    if (!std::isfinite(bounds.hi.*axis - bounds.lo.*axis)) {
      throw error(std::string("its coordinates along ") + name + " span more than a float holds (" +
                  std::to_string(bounds.lo.*axis) + " to " + std::to_string(bounds.hi.*axis) + ")");
    }
  }
  mesh.scalars.reserve(mesh.vertex_count());
  if (!property) {
    // A mesh file's scalar is its height: what a terrain, a bunny or a part
    // reads by at a glance, and in the file's own units.
    for (std::size_t v = 0; v < mesh.vertex_count(); ++v)
      mesh.scalars.push_back(mesh.positions[3 * v + 2]);
    return mesh;
  }
  // Assimp joins and reorders vertices: find each one's value by its
  // position among the file's vertices (the first of equal positions).
  using Key = std::array<std::uint32_t, 3>;
  const auto key = [](const float* p) {
    return Key{std::bit_cast<std::uint32_t>(p[0]), std::bit_cast<std::uint32_t>(p[1]),
               std::bit_cast<std::uint32_t>(p[2])};
  };
  std::map<Key, float> by_position;
  for (std::size_t v = 0; v < property->values.size(); ++v)
    by_position.emplace(key(&property->xyz[3 * v]), property->values[v]);
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
    const auto it = by_position.find(key(&mesh.positions[3 * v]));
    if (it == by_position.end())
      throw error("a vertex Assimp read is none of the file's vertices; cannot colour by '" +
                  colour_by + "'");
    mesh.scalars.push_back(it->second);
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

Box mesh_domain(const TriangleMesh& mesh) {
  Box box = mesh_bounds(mesh);
  const float extent = std::max({box.hi.x - box.lo.x, box.hi.y - box.lo.y, box.hi.z - box.lo.z});
  const float pad = extent > 0 ? 1e-3f * extent : 1.0f;
  constexpr float kMax = std::numeric_limits<float>::max();
  for (float Vec3::*axis : {&Vec3::x, &Vec3::y, &Vec3::z}) {
    if (!(box.lo.*axis < box.hi.*axis)) {
      const float v = box.lo.*axis;
      // Kept finite near a float's limits, and at least a float apart where
      // the pad is below the spacing of floats at v (a flat axis at 1e30).
      box.lo.*axis = std::min(std::max(v - pad, -kMax), std::nextafter(v, -kMax));
      box.hi.*axis = std::max(std::min(v + pad, kMax), std::nextafter(v, kMax));
    }
  }
  return box;
}

TriangleMesh partition_mesh(const TriangleMesh& mesh, const Decomposition& d, int rank) {
  const Box& dom = d.domain();
  const auto grid = d.grid();
  // Block boundaries per axis as cell indices, so ownership follows the same
  // integer grid as every other workload.
  auto cell_of = [&](double c, float lo, float hi) {
    const double t = std::floor((c - lo) / (double(hi) - lo) * d.cells());
    // Clamped before the cast: converting a double outside int's range (a
    // centroid far outside the domain) is undefined behaviour.
    if (!(t > 0)) return 0;
    return int(std::min(t, double(d.cells() - 1)));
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
