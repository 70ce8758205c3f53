#pragma once
/// @brief Renderer: one Embree BVH of a rank's triangles, reused for every view.
#include <cstdint>
#include <memory>

#include "render/camera.hpp"
#include "render/colour_map.hpp"
#include "render/geometry.hpp"
#include "render/image.hpp"

namespace cinesched {

/// What Renderer::render_sample() traced, to scale its time to render()'s.
struct RenderSample {
  std::int64_t tile_pixels = 0;     // pixels of the tiles render() traces (and writes)
  std::int64_t sampled_pixels = 0;  // of those, the ones this sample traced
  std::int64_t sampled_hits = 0;    // of those, the ones that hit the mesh
  std::int64_t written_pixels = 0;  // of render()'s Image::written_span()
  std::int64_t written_first = 0;   // the index of that span's first pixel
};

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
  /// Writes only the 16x16 tiles the mesh's footprint overlaps and clears
  /// what `out.written()` held outside them, leaving `out.written()` those
  /// tiles: an image from reset() costs nothing where the mesh is not.
  void render(const View& view, Image& out, const ScalarColouring& colouring = {}) const;

  /// For estimating what render() costs where rendering whole would take
  /// too long (study/synth_trace): render()'s work for one tile in `stride`
  /// (1, 2, 4, 8 or 16; a staggered lattice) of the tiles render() would
  /// trace, all of them where there are fewer than 4 x stride, and nothing
  /// else. Each sampled tile is traced as render() traces it (same rays,
  /// packets in the same order over the same BVH nodes), but no other pixel
  /// of `out` is written, so `out` is not an image afterwards. Throws
  /// std::invalid_argument on another stride.
  RenderSample render_sample(const View& view, Image& out, int stride) const;

  /// On (the default), only the pixels inside the screen-space bounds of
  /// the mesh's bounding box are traced; the others cannot hit and are left
  /// background, so the image is the same either way. Off traces every
  /// pixel: for measuring what culling saves, and for tests.
  void set_footprint_culling(bool on);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cinesched
