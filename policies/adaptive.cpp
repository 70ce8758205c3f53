// Beyond the paper: chooses the policy (and so the batch size the budget
// allows it) whose plan the simulator finishes first, on the costs of an
// earlier run of the job when it carries one (--costs), estimated ones
// otherwise: the model replay uses, not a second one. Says why in the log
// and in run.json.
#include <fmt/format.h>

#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "policies/in_parallel.hpp"
#include "policies/paper_policies.hpp"
#include "policies/prediction.hpp"
#include "runtime/simulator.hpp"
#include "tasks/estimated_run.hpp"
#include "tasks/image_cost_model.hpp"

namespace cinesched {
namespace {

// The earlier run when it is of this shape, the estimate otherwise.
MeasuredRun costs_of(const PlanRequest& request) {
  const MeasuredRun* measured = request.measured.get();
  if (measured && measured->ranks == request.ranks && measured->job.images == request.images) {
    MeasuredRun run = *measured;
    run.job.budget_bytes = request.budget_bytes;
    return run;
  }
  return estimated_run(request);
}

}  // namespace

PolicyPlan plan_adaptive(const PlanRequest& request) {
  const MeasuredRun run = costs_of(request);
  const ImageCostModel costs(run, default_network(run));
  const SimulatedMachine machine = machine_of(run);
  nlohmann::ordered_json predictions;
  double best = std::numeric_limits<double>::infinity();
  std::optional<PolicyPlan> chosen;
  std::string chosen_name;
  // Every candidate's plan first, so that their collectives are costed
  // together (most of the time at thousands of ranks), then their
  // simulations: each step side by side on the caller's oneTBB workers.
  std::vector<const Policy*> candidates;
  for (const Policy& candidate : policies()) {
    if (!candidate.learns) candidates.push_back(&candidate);  // the policies that do not choose
  }
  std::vector<std::optional<PolicyPlan>> plans(candidates.size());
  in_parallel(candidates.size(),
              [&](std::size_t k) { plans[k] = candidates[k]->make_plan(request); });
  std::vector<const Plan*> made;
  for (const auto& p : plans) made.push_back(&p->plan);
  costs.precompute(made);
  std::vector<double> seconds(candidates.size());
  in_parallel(candidates.size(), [&](std::size_t k) {
    seconds[k] = simulate(plans[k]->plan, costs, machine).seconds;
  });
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    predictions[std::string(candidates[k]->name)] = {{"batch_size", plans[k]->batch_size},
                                                     {"predicted_seconds", seconds[k]}};
    if (!chosen || seconds[k] < best) {
      best = seconds[k];
      chosen = std::move(*plans[k]);
      chosen_name = candidates[k]->name;
    }
  }
  const std::string from = run.source == "estimate" ? "estimated" : "measured";
  chosen->details["chosen_policy"] = chosen_name;
  chosen->details["costs"] = from;
  chosen->details["why"] =
      fmt::format("{} has the least simulated time, {:.3f} s, on {} costs ({})", chosen_name, best,
                  from, run.source);
  chosen->details["predictions"] = predictions;
  return std::move(*chosen);
}

}  // namespace cinesched
