// Fuzz target: the mesh loader of `--workload mesh:PATH`.
//
// ply_problem (render/ply_check.hpp) on the bytes, then read_mesh on them as
// a file, named .obj, .stl and .ply (the names of the formats the loader
// documents; a file that starts with "ply" is read as PLY whatever its name),
// then what the mesh workload does with a mesh read: its domain and its
// partition over a few rank counts. Bad input must end in MeshFileError; a
// mesh that is accepted must be one the renderer can take.
//
// Not fuzzed: Assimp's other loaders, which read a file whose name has none
// of these extensions (docs/RELIABILITY.md, "Fuzzing").
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "render/decomposition.hpp"
#include "render/mesh_file.hpp"
#include "render/ply_check.hpp"
#include "tests/fuzz/fuzz_check.hpp"

namespace cinesched {
namespace {

// A private directory holding the input and one name for it per extension
// (symbolic links, so the input is written once). Removed at exit.
class InputFile {
 public:
  InputFile() {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/cinesched-mesh-fuzz-XXXXXX";
    FUZZ_CHECK(::mkdtemp(pattern.data()) != nullptr, "cannot make a temporary directory");
    dir_ = pattern;
    for (const char* ext : kExtensions) {
      FUZZ_CHECK(::symlink("input", path(ext).c_str()) == 0, "cannot make a symbolic link");
    }
  }
  ~InputFile() {
    for (const char* ext : kExtensions) ::unlink(path(ext).c_str());
    ::unlink((dir_ + "/input").c_str());
    ::rmdir(dir_.c_str());
  }

  void write(std::string_view bytes) const { fuzz_write_file(dir_ + "/input", bytes); }

  std::string path(const char* ext) const { return dir_ + "/input." + ext; }

  static constexpr const char* kExtensions[] = {"obj", "stl", "ply"};

 private:
  std::string dir_;
};

// What the renderer and the partition rely on in a mesh read_mesh returned.
void check_mesh(const TriangleMesh& mesh) {
  FUZZ_CHECK(!mesh.indices.empty() && mesh.indices.size() % 3 == 0, "not whole triangles");
  FUZZ_CHECK(mesh.positions.size() % 3 == 0, "not whole vertices");
  FUZZ_CHECK(mesh.scalars.size() == mesh.vertex_count(), "a scalar per vertex");
  for (float x : mesh.positions) FUZZ_CHECK(std::isfinite(x), "a coordinate is not finite");
  for (float s : mesh.scalars) FUZZ_CHECK(std::isfinite(s), "a scalar is not finite");
  for (std::uint32_t i : mesh.indices) FUZZ_CHECK(i < mesh.vertex_count(), "an index is outside");
}

// The mesh workload's steps after reading: every triangle has exactly one
// owner, for any rank count.
void check_partition(const TriangleMesh& mesh) {
  const Box domain = mesh_domain(mesh);
  for (int ranks : {1, 3, 8}) {
    const Decomposition d(ranks, 8, domain);
    std::size_t owned = 0;
    for (int r = 0; r < ranks; ++r) {
      const TriangleMesh mine = partition_mesh(mesh, d, r);
      FUZZ_CHECK(mine.scalars.size() == mine.vertex_count(), "a partition's scalars");
      for (std::uint32_t i : mine.indices) {
        FUZZ_CHECK(i < mine.vertex_count(), "a partition's index is outside");
      }
      owned += mine.triangle_count();
    }
    FUZZ_CHECK(owned == mesh.triangle_count(), "a triangle with no owner or two");
  }
}

// read_mesh on `path`: a mesh that passes check_mesh, or MeshFileError.
bool read_one(const std::string& path) {
  try {
    const TriangleMesh mesh = read_mesh(path);
    check_mesh(mesh);
    check_partition(mesh);
    return true;
  } catch (const MeshFileError&) {
    return false;
  }
}

}  // namespace
}  // namespace cinesched

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cinesched;
  static const InputFile input;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  // Returns its reason; a throw would be a bug. What read_mesh checks is
  // what it gives Assimp (ply_for_assimp).
  std::string copy;
  const std::string problem = ply_problem(bytes);
  const std::string problem_read = ply_problem(ply_for_assimp(bytes, copy));
  input.write(bytes);
  if (looks_like_ply(bytes)) {
    // Read as PLY whatever the name: once is enough, and a file its check
    // refused never reaches Assimp.
    const bool read = read_one(input.path("ply"));
    FUZZ_CHECK(!read || problem_read.empty(), "a PLY file ply_problem refused was read");
    return 0;
  }
  for (const char* ext : InputFile::kExtensions) read_one(input.path(ext));
  return 0;
}
