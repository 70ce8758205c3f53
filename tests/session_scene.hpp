#pragma once
/// @brief The scene the Session's MPI tests render, and its single-rank reference images.
///
/// One imbalanced mesh (scalar = x) split across the ranks by triangle, so
/// that the composite of every rank's part equals a render of the whole.
#include <tbb/task_arena.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"
#include "runtime/comm.hpp"
#include "tasks/step_input.hpp"

namespace cinesched::session_scene {

inline constexpr int kWidth = 40, kHeight = 32;
inline const Box kBounds{{-1, -1, -1}, {1, 1, 1}};

/// The whole scene as one mesh, scalar = x.
inline TriangleMesh whole_scene() {
  Decomposition one(1, 12, kBounds);
  TriangleMesh mesh = build_workload(parse_workload("imbalanced"), one, 0);
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) mesh.scalars[v] = mesh.positions[3 * v];
  return mesh;
}

/// This rank's part of `whole`: ownership by triangle.
inline TriangleMesh my_part(const TriangleMesh& whole, const Comm& comm) {
  return partition_mesh(whole, Decomposition(comm.size(), 12, kBounds), comm.rank());
}

/// A step of `mesh` at `time` (cycle = 10 x time): `views` cinema views of
/// kBounds at kWidth x kHeight, coloured by the scalar over -1..1.
inline StepInput scene_step(const TriangleMesh& mesh, int views, double time, ImageType type) {
  StepInput step;
  step.time = time;
  step.cycle = std::int64_t(time * 10);
  step.mesh = mesh.view();
  step.bounds = kBounds;
  step.views = make_views(CameraSetKind::cinema, views, kBounds, kWidth, kHeight);
  step.type = type;
  step.width = kWidth;
  step.height = kHeight;
  step.colouring = {.enabled = true, .lo = -1, .hi = 1};
  return step;
}

/// `step`'s images of `whole` rendered by one Renderer on one thread: what
/// every policy, rank count and thread count must deliver.
inline std::vector<Image> reference_images(const TriangleMesh& whole, const StepInput& step) {
  tbb::task_arena arena(1);
  std::unique_ptr<Renderer> r;
  arena.execute([&] { r = std::make_unique<Renderer>(whole); });
  std::vector<Image> out;
  for (const View& v : step.views) {
    Image img(step.type, step.width, step.height);
    arena.execute([&] { r->render(v, img, step.colouring); });
    out.push_back(std::move(img));
  }
  return out;
}

}  // namespace cinesched::session_scene
