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
  std::size_t triangles = 0;  // this rank's; the mesh itself lives on in the BVH only
  std::vector<View> views;
  std::unique_ptr<Renderer> renderer;
  ScalarColouring colouring;  // static images: by the vertex scalar, or one colour
};

/// Builds rank `rank`'s share of the job's scene; the BVH is built inside
/// `arena` so that its threads do the work.
Scene build_scene(const Job& job, int rank, int ranks, tbb::task_arena& arena);

}  // namespace cinesched
