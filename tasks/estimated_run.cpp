#include "tasks/estimated_run.hpp"

#include <cmath>

namespace cinesched {

MeasuredRun estimated_run(const PlanRequest& request) {
  constexpr double kSecondsPerRay = 1.0 / 30e6;
  // bench/encode_rate on the wavelet job's 1024^2 images (docs/PERFORMANCE.md,
  // "Encoders"): 8.4 ms per PNG, 28 ms per explorable OpenEXR.
  const double write_seconds_per_pixel = request.type == ImageType::static_color ? 8.0e-9 : 2.7e-8;
  MeasuredRun run;
  run.source = "estimate";
  run.job = job_of_request(request);
  run.ranks = request.ranks;
  run.rank_counts = {request.ranks};
  const double pixels = double(request.width) * request.height;
  const std::size_t n = std::size_t(request.ranks) * request.images;
  run.render.assign(n, pixels * kSecondsPerRay);
  run.active_pixels.assign(n, pixels * std::min(1.0, std::pow(double(request.ranks), -2.0 / 3.0)));
  run.write_seconds_per_image = pixels * write_seconds_per_pixel;
  return run;
}

}  // namespace cinesched
