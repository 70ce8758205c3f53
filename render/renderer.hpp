#pragma once
/// @brief Renderer: one Embree BVH of a rank's triangles, reused for every view.
#include <memory>

#include "render/camera.hpp"
#include "render/colour_map.hpp"
#include "render/geometry.hpp"
#include "render/image.hpp"

namespace cinesched {

class Renderer {
 public:
  /// Builds the BVH. Must be called inside the oneTBB arena that will render,
  /// so the build uses that arena's threads.
  /// `mesh` is read during construction only: Embree keeps its own copy,
  /// with the padding its SIMD loads need. Throws std::invalid_argument if
  /// counts disagree, an index is out of range or a coordinate is not finite.
  explicit Renderer(const MeshView& mesh);
  explicit Renderer(const TriangleMesh& mesh) : Renderer(mesh.view()) {}
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders `view` into `out` (which sets type and size). Deterministic:
  /// bit-identical for any number of threads. Static images are shaded in
  /// one base colour, or in `colouring`'s map of the vertex scalar.
  void render(const View& view, Image& out, const ScalarColouring& colouring = {}) const;

  /// On (the default), only the pixels inside the screen-space bounds of
  /// the mesh's bounding box are traced; the others cannot hit and are
  /// written as misses, so the image is the same either way. Off traces
  /// every pixel: for measuring what culling saves, and for tests.
  void set_footprint_culling(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cinesched
