#pragma once
/// @brief PlanRequest: what a policy plans from (tasks/policy.hpp).
///
/// The images of a step (how many, their size and type), the ranks, the
/// compositor, the memory budget and, for a policy that learns, the costs
/// of an earlier run: nothing of the scene, the cameras or where the images
/// go. The CLI's Job makes one (Job::plan_request), the Session one per step.
#include <cstdint>
#include <memory>

#include "composite/compositor.hpp"
#include "render/image.hpp"
#include "runtime/memory_budget.hpp"

namespace cinesched {

struct MeasuredRun;

struct PlanRequest {
  int ranks = 1;
  int images = 0;
  int width = 0, height = 0;
  ImageType type = ImageType::static_color;
  CompositeOptions compositor;
  std::uint64_t budget_bytes = kUnlimitedBytes;  // per rank
  /// Costs of an earlier run (tasks/measured_run.hpp) that a learning policy
  /// replays when they are of this request's ranks and images; null: none.
  std::shared_ptr<const MeasuredRun> measured;

  std::uint64_t image_bytes() const { return cinesched::image_bytes(type, width, height); }
};

}  // namespace cinesched
