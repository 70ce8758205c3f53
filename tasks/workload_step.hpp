#pragma once
/// @brief The built-in workloads and mesh files as producers of a Session step.
///
/// What a host hands the Session, made from a Job: this rank's triangles on
/// the job's block grid, the whole domain as bounds, and the job's camera
/// set. The CLI renders through the Session with this, as a host would.
#include "tasks/job.hpp"
#include "tasks/step_input.hpp"

namespace cinesched {

class WorkloadStep {
 public:
  /// Rank `rank`'s share of `job`'s scene among `ranks`.
  WorkloadStep(const Job& job, int rank, int ranks);
  // `step.mesh` views `mesh_`: copying would leave the copy viewing ours.
  WorkloadStep(const WorkloadStep&) = delete;
  WorkloadStep& operator=(const WorkloadStep&) = delete;

  const StepInput& step() const { return step_; }

 private:
  TriangleMesh mesh_;
  StepInput step_;
};

}  // namespace cinesched
