#pragma once
/// @brief Renderer: one Embree BVH of a rank's triangles, reused for every view.
#include <memory>

#include "render/camera.hpp"
#include "render/geometry.hpp"
#include "render/image.hpp"

namespace cinesched {

class Renderer {
 public:
  /// Builds the BVH. Must be called inside the oneTBB arena that will render,
  /// so the build uses that arena's threads.
  explicit Renderer(const TriangleMesh& mesh);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders `view` into `out` (which sets type and size). Deterministic:
  /// bit-identical for any number of threads.
  void render(const View& view, Image& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cinesched
