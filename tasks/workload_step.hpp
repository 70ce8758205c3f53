#pragma once
/// @brief The built-in workloads and mesh files as producers of a Session step.
///
/// What a host hands the Session, made from a Job: this rank's triangles on
/// the job's block grid, the whole domain as bounds, and the job's camera
/// set. The CLI renders through the Session with this, as a host would.
#include <memory>

#include "render/workload.hpp"
#include "tasks/job.hpp"
#include "tasks/step_input.hpp"

namespace cinesched {

class WorkloadStep {
 public:
  /// Rank `rank`'s share of `job`'s scene among `ranks`: `geometry` when
  /// given (read once by a caller that runs the job several times; for the
  /// same ranks and cells), made here otherwise.
  WorkloadStep(const Job& job, int rank, int ranks,
               std::shared_ptr<const RankGeometry> geometry = nullptr);
  // `step.mesh` views the geometry: a copy would view ours.
  WorkloadStep(const WorkloadStep&) = delete;
  WorkloadStep& operator=(const WorkloadStep&) = delete;

  const StepInput& step() const { return step_; }
  /// The job's whole camera set: step().views, or a superset of them for a
  /// job of some views (Job::subset).
  const std::vector<View>& camera_set() const { return camera_set_; }

 private:
  std::shared_ptr<const RankGeometry> geometry_;
  StepInput step_;
  std::vector<View> camera_set_;
};

}  // namespace cinesched
