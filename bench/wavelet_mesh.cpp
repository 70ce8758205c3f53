// The mesh of the end-to-end comparison with ParaView's pvbatch: the Wavelet
// source (vtkRTAnalyticSource) on extent [-63,64]^3, contoured at RTData
// 157 by this project's marching cubes, written as binary PLY by Assimp's
// exporter and read back through the CLI's own mesh loader as a check.
//
//   wavelet_mesh --out wavelet.ply [--extent=-63,64] [--iso 157]
//
// Prints the triangle and vertex counts; bench/throughput.sh calls it once.
// At the default extent: 271,238 triangles, 136,745 vertices. Issue 14
// quotes 274,090 (1 % more) for ParaView's own contour; rt_data follows
// vtkRTAnalyticSource's code, and neither the other sign of the coordinates
// (272,634) nor dividing by the 128 points instead of the width 127
// (271,126; both: 273,298) gives that count either.
#include <assimp/scene.h>

#include <CLI/CLI.hpp>
#include <assimp/Exporter.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "render/decomposition.hpp"
#include "render/isosurface.hpp"
#include "render/mesh_file.hpp"
#include "runtime/atomic_file.hpp"

namespace {

using namespace cinesched;

/// vtkRTAnalyticSource's RTData with ParaView's defaults, at point (x, y, z)
/// of an image of spacing 1 and origin 0 whose whole extent is [lo, hi] on
/// every axis, computed as vtkRTAnalyticSource::ExecuteDataWithInformation
/// does: each coordinate is Center - x (Center 0) over the whole extent's
/// width hi - lo, the Gaussian in double, each sine term rounded to float,
/// the sum stored as float (RTData is a vtkFloatArray).
float rt_data(const Vec3& p, int lo, int hi) {
  constexpr double kMaximum = 255, kStandardDeviation = 0.5;
  constexpr double kXFreq = 60, kYFreq = 30, kZFreq = 40, kXMag = 10, kYMag = 18, kZMag = 5;
  const double scale = 1.0 / double(hi - lo);
  const double x = (0.0 - double(p.x)) * scale, y = (0.0 - double(p.y)) * scale,
               z = (0.0 - double(p.z)) * scale;
  const double sum = z * z + y * y + x * x;
  const double temp2 = 1.0 / (2.0 * kStandardDeviation * kStandardDeviation);
  const auto xfactor = float(kXMag * std::sin(kXFreq * x));
  const auto yfactor = float(kYMag * std::sin(kYFreq * y));
  const auto zfactor = float(kZMag * std::cos(kZFreq * z));
  return float(kMaximum * std::exp(-sum * temp2) + xfactor + yfactor + zfactor);
}

/// Writes `mesh` as binary little-endian PLY through Assimp's exporter, to a
/// temporary name renamed once complete (a killed run leaves no half file
/// under `path` for a later run to take as the cached mesh).
void write_ply(const TriangleMesh& mesh, const std::filesystem::path& path) {
  aiScene scene;  // owns, and deletes, everything hung on it below
  scene.mRootNode = new aiNode();
  scene.mRootNode->mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  scene.mNumMaterials = 1;
  scene.mMaterials = new aiMaterial*[1];
  scene.mMaterials[0] = new aiMaterial();
  scene.mNumMeshes = 1;
  scene.mMeshes = new aiMesh*[1];
  scene.mMeshes[0] = new aiMesh();
  aiMesh& out = *scene.mMeshes[0];
  out.mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out.mMaterialIndex = 0;
  out.mNumVertices = unsigned(mesh.vertex_count());
  out.mVertices = new aiVector3D[out.mNumVertices];
  for (unsigned v = 0; v < out.mNumVertices; ++v) {
    out.mVertices[v] = {mesh.positions[3 * v], mesh.positions[3 * v + 1],
                        mesh.positions[3 * v + 2]};
  }
  out.mNumFaces = unsigned(mesh.triangle_count());
  out.mFaces = new aiFace[out.mNumFaces];
  for (unsigned f = 0; f < out.mNumFaces; ++f) {
    out.mFaces[f].mNumIndices = 3;
    out.mFaces[f].mIndices =
        new unsigned[3]{mesh.indices[3 * f], mesh.indices[3 * f + 1], mesh.indices[3 * f + 2]};
  }
  write_file_atomically(path,
                        [&](const std::filesystem::path& tmp) {
                          Assimp::Exporter exporter;
                          if (exporter.Export(&scene, "plyb", tmp.string()) != AI_SUCCESS) {
                            throw std::runtime_error("cannot write '" + path.string() +
                                                     "': " + exporter.GetErrorString());
                          }
                        },
                        {.sync = Sync::contents});
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<int> extent{-63, 64};
  double iso = 157;
  CLI::App app{"ParaView's Wavelet source contoured at RTData 157, as binary PLY"};
  app.add_option("--out", out, "PLY file to write")->required();
  app.add_option("--extent", extent, "whole extent LO,HI on every axis (points LO..HI)")
      ->delimiter(',')
      ->expected(2)
      ->capture_default_str();
  app.add_option("--iso", iso, "contour value of RTData")->capture_default_str();
  try {
    app.parse(argc, argv);
    if (extent[1] - extent[0] < 2) throw CLI::ValidationError("--extent", "needs HI - LO >= 2");
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const int lo = extent[0], hi = extent[1];
  try {
    const auto start = std::chrono::steady_clock::now();
    // One rank's block over the whole extent: grid vertex i lands on the
    // point lo + i exactly (Decomposition::vertex rounds once from double).
    const Decomposition whole(
        1, hi - lo, Box{{float(lo), float(lo), float(lo)}, {float(hi), float(hi), float(hi)}});
    const TriangleMesh mesh = marching_cubes(
        whole, 0, [lo, hi](const Vec3& p) { return rt_data(p, lo, hi); }, float(iso));
    if (mesh.triangle_count() == 0) {
      std::fprintf(stderr, "wavelet_mesh: the contour at %g is empty\n", iso);
      return 1;
    }
    write_ply(mesh, out);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // Through the loader `render --workload mesh:FILE` uses: the file must
    // give back every triangle written.
    const TriangleMesh back = read_mesh(out);
    if (back.triangle_count() != mesh.triangle_count()) {
      std::fprintf(stderr, "wavelet_mesh: wrote %zu triangles to %s but read back %zu\n",
                   mesh.triangle_count(), out.c_str(), back.triangle_count());
      return 1;
    }
    std::printf(
        "wavelet extent [%d,%d]^3, contour at %g: %zu triangles, %zu vertices "
        "(read back: %zu triangles), %s, %.2f s\n",
        lo, hi, iso, mesh.triangle_count(), mesh.vertex_count(), back.triangle_count(), out.c_str(),
        seconds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wavelet_mesh: %s\n", e.what());
    return 1;
  }
  return 0;
}
