#include "tasks/scene.hpp"

namespace cinesched {

Box job_domain() { return Box{{-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 1.0f}}; }

Scene build_scene(const Job& job, int rank, int ranks, tbb::task_arena& arena) {
  // A mesh file brings its own bounds; the synthetic workloads use the unit box.
  Box domain = workload_domain(job.workload, job_domain());
  Decomposition decomposition(ranks, job.cells, domain);
  TriangleMesh mesh = build_workload(job.workload, decomposition, rank);
  std::vector<View> views = make_views(job.camera, job.images, domain, job.width, job.height);
  std::unique_ptr<Renderer> renderer;
  arena.execute([&] { renderer = std::make_unique<Renderer>(mesh); });
  // Embree copied the triangles into its BVH: drop ours rather than hold
  // the geometry twice outside any budget.
  return Scene{mesh.triangle_count(), std::move(views), std::move(renderer), {}};
}

}  // namespace cinesched
