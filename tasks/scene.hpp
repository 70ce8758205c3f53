#pragma once
/// @brief Scene: one rank's geometry, its BVH and the views of a Job.
#include <memory>
#include <vector>

#include <tbb/task_arena.h>

#include "render/decomposition.hpp"
#include "render/renderer.hpp"
#include "tasks/job.hpp"

namespace cinesched {

struct Scene {
  Decomposition decomposition;
  std::size_t triangles = 0;  // this rank's; the mesh itself lives on in the BVH only
  std::vector<View> views;
  std::unique_ptr<Renderer> renderer;
};

/// Builds rank `rank`'s share of the job's scene; the BVH is built inside
/// `arena` so that its threads do the work. The geometry is `geometry` when
/// given (made once by the caller for several runs, for the same ranks and
/// cells), else made here by workload_geometry.
Scene build_scene(const Job& job, int rank, int ranks, tbb::task_arena& arena,
                  const RankGeometry* geometry = nullptr);

}  // namespace cinesched
