#pragma once
/// @brief The built-in workloads and mesh files as producers of a Session step.
///
/// What a host hands the Session, made from a Job: this rank's triangles on
/// the job's block grid, the whole domain as bounds, and the job's camera
/// set. The CLI renders through the Session with this, as a host would.
#include <memory>

#include "render/workload.hpp"
#include "runtime/comm.hpp"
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
  /// Sets step().colouring (see job_colouring).
  void set_colouring(const ScalarColouring& colouring) { step_.colouring = colouring; }
  /// The job's whole camera set: step().views, or a superset of them for a
  /// job of some views (Job::subset).
  const std::vector<View>& camera_set() const { return camera_set_; }

 private:
  std::shared_ptr<const RankGeometry> geometry_;
  StepInput step_;
  std::vector<View> camera_set_;
};

/// The colouring of `job`'s static images for a step whose triangles on this
/// rank are `mine`: its map over its range, or without one over the least and
/// greatest scalar of any rank's triangles (one reduction, collective), so
/// every image of the job spans the same range whatever the rank count. A
/// scalar that is the same everywhere is centred in a range of width 1.
/// Disabled for a flat job and where no rank has a triangle.
ScalarColouring job_colouring(const JobColouring& colouring, const MeshView& mine,
                              const Comm& comm);

}  // namespace cinesched
