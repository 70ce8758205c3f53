#include "tasks/scene.hpp"

#include <optional>
#include <stdexcept>

namespace cinesched {

Box job_domain() { return Box{{-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 1.0f}}; }

Scene build_scene(const Job& job, int rank, int ranks, tbb::task_arena& arena,
                  const RankGeometry* geometry) {
  // A mesh file brings its own bounds; the synthetic workloads use the unit box.
  std::optional<RankGeometry> made;
  if (geometry == nullptr) {
    made.emplace(workload_geometry(job.workload, job_domain(), ranks, job.cells, rank));
    geometry = &*made;
  }
  const Decomposition& decomposition = geometry->decomposition;
  if (decomposition.ranks() != ranks || decomposition.cells() != job.cells ||
      geometry->rank != rank) {
    throw std::logic_error("build_scene: the geometry given is not this rank's of this job");
  }
  const Box& domain = decomposition.domain();
  std::vector<View> views = make_views(job.camera, job.images, domain, job.width, job.height);
  std::unique_ptr<Renderer> renderer;
  arena.execute([&] { renderer = std::make_unique<Renderer>(geometry->triangles); });
  // Embree copied the triangles into its BVH: drop ours (unless the caller
  // keeps them) rather than hold the geometry twice outside any budget.
  return Scene{decomposition, geometry->triangles.triangle_count(), std::move(views),
               std::move(renderer)};
}

}  // namespace cinesched
