#include "tasks/workload_step.hpp"

#include <stdexcept>

namespace cinesched {

WorkloadStep::WorkloadStep(const Job& job, int rank, int ranks,
                           std::shared_ptr<const RankGeometry> geometry)
    : geometry_(std::move(geometry)) {
  // A mesh file brings its own bounds; the synthetic workloads use the unit box.
  if (!geometry_) {
    geometry_ = std::make_shared<const RankGeometry>(
        workload_geometry(job.workload, job_domain(), ranks, job.cells, rank));
  }
  const Decomposition& d = geometry_->decomposition;
  if (d.ranks() != ranks || d.cells() != job.cells || geometry_->rank != rank) {
    throw std::logic_error("WorkloadStep: the geometry given is not this rank's of this job");
  }
  const Box& domain = d.domain();
  step_.mesh = geometry_->triangles.view();
  step_.bounds = domain;
  camera_set_ = make_views(job.camera, job.camera_set_size(), domain, job.width, job.height);
  for (int i = 0; i < job.images; ++i) step_.views.push_back(camera_set_.at(job.view_number(i)));
  step_.type = job.type;
  step_.width = job.width;
  step_.height = job.height;
}

}  // namespace cinesched
