#include "tasks/workload_step.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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
  camera_set_ = make_views(job.camera, job.camera_set_size(), domain);
  for (int i = 0; i < job.images; ++i) step_.views.push_back(camera_set_.at(job.view_number(i)));
  step_.type = job.type;
  step_.width = job.width;
  step_.height = job.height;
}

ScalarColouring job_colouring(const JobColouring& colouring, const MeshView& mine,
                              const Comm& comm) {
  ScalarColouring out{.enabled = colouring.by_scalar, .lo = 0, .hi = 1, .map = colouring.map};
  if (!out.enabled) return out;
  if (colouring.range) {
    out.lo = (*colouring.range)[0];
    out.hi = (*colouring.range)[1];
    return out;
  }
  // Over the vertices triangles use: those are what any decomposition of
  // the scene holds, where a block's unused vertices need not be.
  float range[2] = {std::numeric_limits<float>::infinity(),
                    std::numeric_limits<float>::infinity()};  // {min, -max}
  if (!mine.scalars.empty()) {
    for (std::uint32_t v : mine.indices) {
      range[0] = std::min(range[0], mine.scalars[v]);
      range[1] = std::min(range[1], -mine.scalars[v]);
    }
  }
  float global[2];
  check_mpi(MPI_Allreduce(range, global, 2, MPI_FLOAT, MPI_MIN, comm.handle()), "MPI_Allreduce");
  const float lo = global[0], hi = -global[1];
  if (!(lo <= hi) || !std::isfinite(lo) || !std::isfinite(hi)) {
    out.enabled = false;  // no triangle anywhere (or no finite scalar): nothing to colour
  } else if (lo < hi) {
    out.lo = lo, out.hi = hi;
  } else {
    out.lo = lo - 0.5f, out.hi = lo + 0.5f;
  }
  return out;
}

}  // namespace cinesched
