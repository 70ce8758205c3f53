#include "tasks/workload_step.hpp"

#include "render/decomposition.hpp"
#include "render/workload.hpp"

namespace cinesched {

WorkloadStep::WorkloadStep(const Job& job, int rank, int ranks) {
  // A mesh file brings its own bounds; the synthetic workloads use the unit box.
  const Box domain = workload_domain(job.workload, job_domain());
  mesh_ = build_workload(job.workload, Decomposition(ranks, job.cells, domain), rank);
  step_.mesh = mesh_.view();
  step_.bounds = domain;
  step_.views = make_views(job.camera, job.images, domain, job.width, job.height);
  step_.type = job.type;
  step_.width = job.width;
  step_.height = job.height;
}

}  // namespace cinesched
