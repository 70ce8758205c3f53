#include "tasks/estimated_run.hpp"

#include <cmath>

namespace cinesched {

MeasuredRun estimated_run(const Job& job, int ranks) {
  constexpr double kSecondsPerRay = 1.0 / 30e6;
  constexpr double kWriteBytesPerSecond = 100e6;
  MeasuredRun run;
  run.source = "estimate";
  run.job = job;
  run.job.measured.reset();
  run.ranks = ranks;
  run.rank_counts = {ranks};
  const double pixels = double(job.width) * job.height;
  const std::size_t n = std::size_t(ranks) * job.images;
  run.render.assign(n, pixels * kSecondsPerRay);
  run.active_pixels.assign(n, pixels * std::min(1.0, std::pow(double(ranks), -2.0 / 3.0)));
  run.write_seconds_per_image = double(job.image_bytes()) / kWriteBytesPerSecond;
  return run;
}

}  // namespace cinesched
