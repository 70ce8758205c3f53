#pragma once
/// @brief StepInput: what a host hands the Session for one time step.
///
/// Every rank passes its own triangles; everything else (bounds, views,
/// image settings, time) must be the same on every rank.
#include <cstdint>
#include <vector>

#include <cinesched/render/camera.hpp>
#include <cinesched/render/colour_map.hpp>
#include <cinesched/render/geometry.hpp>
#include <cinesched/render/image.hpp>

namespace cinesched {

struct StepInput {
  double time = 0;  // the simulation's time: data.csv's `time` column
  std::int64_t cycle = 0;

  /// This rank's triangles, read in place while render() runs and never
  /// kept: Embree copies them once into its BVH (render/renderer.hpp).
  MeshView mesh;
  /// False: this rank's triangles are those of the previous step, whose
  /// BVH is reused (`mesh` is then not read). The first step builds it.
  bool geometry_changed = true;

  /// The whole domain, fixed across steps: what the camera sets frame, so
  /// views do not drift as the geometry moves.
  Box bounds{{-1, -1, -1}, {1, 1, 1}};
  /// The images to make, in priority order: a camera set of `bounds`
  /// (make_views in render/camera.hpp, which frames them for `width` x
  /// `height` at render time) or the host's own cameras.
  std::vector<View> views;

  ImageType type = ImageType::static_color;
  int width = 512;
  int height = 512;
  /// Static images: colour by the vertex scalar over this global range
  /// (ignored when the mesh has no scalars).
  ScalarColouring colouring;

  /// > 0: render only the largest prefix of `views` that the replay model
  /// predicts to fit this many seconds (tasks/time_budget.hpp), at least one
  /// view; the model learns from every step rendered under a budget. 0:
  /// every view.
  double time_budget_seconds = 0;
};

}  // namespace cinesched
