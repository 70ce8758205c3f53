#include "policies/cost_model.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "policies/batching.hpp"

namespace cinesched {

CostTable job_costs(const Job& job, int ranks, const MachineModel& m) {
  CostTable t;
  const bool usable = job.measured_costs && job.measured_costs->ranks == ranks &&
                      job.measured_costs->images == job.images;
  if (usable) t = *job.measured_costs;
  t.ranks = ranks;
  t.images = job.images;
  const double bytes = double(job.image_bytes());
  const double share = double(ranks - 1) / ranks;  // of an image that crosses the network
  const double exchange = bytes * share / m.bandwidth_bytes_per_second;
  if (!usable) {
    // Every rank traces every pixel's ray: a miss costs little less than a hit.
    t.render.assign(std::size_t(ranks) * job.images,
                    double(job.width) * job.height * m.seconds_per_ray);
  }
  // Fill the composite figures the measurement did not cover.
  if (t.composite_per_image == 0) {
    t.composite_per_image = m.latency_seconds * 2 * (ranks - 1) + 2 * exchange;
  }
  if (t.multi_composite_per_image == 0) {
    t.multi_composite_per_image = exchange + m.latency_seconds * (ranks - 1) / std::max(1, job.images);
  }
  if (t.gather_per_image == 0) t.gather_per_image = exchange;
  return t;
}

namespace {

double slowest_rank_render(const CostTable& c, const std::vector<int>& batch) {
  double worst = 0;
  for (int p = 0; p < c.ranks; ++p) {
    double sum = 0;
    for (int i : batch) sum += c.r(p, i);
    worst = std::max(worst, sum);
  }
  return worst;
}

}  // namespace

double predict_seconds(std::string_view policy, const CostTable& c, int k) {
  const auto bs = batches(c.images, std::max(1, k));
  double total = 0;
  if (policy == "traditional") {
    for (int i = 0; i < c.images; ++i) total += slowest_rank_render(c, {i}) + c.composite_per_image;
    return total;
  }
  if (policy == "pipelined") {
    // Batch b's composite runs while batch b+1 renders: each step costs
    // the longer of the two; the first render and the last composite show.
    double previous_composite = 0;
    for (const auto& b : bs) {
      total += std::max(slowest_rank_render(c, b), previous_composite);
      previous_composite = c.multi_composite_per_image * double(b.size());
    }
    return total + previous_composite;
  }
  for (const auto& b : bs) {
    const double n = double(b.size());
    total += slowest_rank_render(c, b);
    if (policy == "render-then-composite") {
      total += n * c.composite_per_image;
    } else if (policy == "multi-composite") {
      total += n * (c.multi_composite_per_image + c.gather_per_image);
    } else if (policy == "no-gather") {
      total += n * c.multi_composite_per_image;
    } else {
      throw std::invalid_argument("no cost model for policy '" + std::string(policy) + "'");
    }
  }
  return total;
}

}  // namespace cinesched
