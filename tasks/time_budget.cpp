#include "tasks/time_budget.hpp"

#include "composite/composite_cost.hpp"
#include "tasks/image_cost_model.hpp"

namespace cinesched {
namespace {

// `costs` reshaped to `request`'s views: view i costs what view i mod measured cost.
MeasuredRun for_request(const MeasuredRun& costs, const PlanRequest& request) {
  const int ranks = request.ranks;
  MeasuredRun run = costs;
  run.job = job_of_request(request);
  run.ranks = ranks;
  run.rank_counts = {ranks};
  const int measured = costs.job.images, n = request.images;
  // Image i costs what measured image i mod `measured` did, per rank (an
  // array the run did not record stays empty).
  auto for_images = [&](const std::vector<double>& per_image) {
    std::vector<double> out(per_image.empty() ? 0 : std::size_t(ranks) * n);
    for (std::size_t e = 0; e < out.size(); ++e) {
      out[e] = per_image.at(e / n * measured + e % n % measured);
    }
    return out;
  };
  run.render = for_images(costs.render);
  run.active_pixels = for_images(costs.active_pixels);
  run.written_pixels = for_images(costs.written_pixels);
  run.written_first = for_images(costs.written_first);
  run.drawn_pixels = for_images(costs.drawn_pixels);
  run.collectives.clear();
  return run;
}

}  // namespace

double simulated_seconds(const Policy& policy, const PlanRequest& request, const MeasuredRun& costs,
                         const NetworkModel& network, const SimulatedMachine& machine) {
  const MeasuredRun run = for_request(costs, request);
  const ImageCostModel model(run, network);
  return simulate(policy.make_plan(request).plan, model, machine).seconds;
}

ViewChoice choose_views(const Policy& policy, const PlanRequest& request, const StepCosts& costs,
                        const SimulatedMachine& machine, double seconds) {
  auto predicted = [&](int k) {
    PlanRequest some = request;
    some.images = k;
    return costs.scale * simulated_seconds(policy, some, costs.run, costs.network, machine);
  };
  // More views never take less time: bisect for the last k that fits.
  int lo = 1, hi = request.images;
  double at_lo = predicted(1);
  if (at_lo > seconds) return {1, at_lo};
  const double at_hi = predicted(hi);
  if (at_hi <= seconds) return {hi, at_hi};
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    const double t = predicted(mid);
    if (t <= seconds) {
      lo = mid;
      at_lo = t;
    } else {
      hi = mid;
    }
  }
  return {lo, at_lo};
}

}  // namespace cinesched
