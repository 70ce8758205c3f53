// Beyond the paper: chooses the policy (and so the batch size the budget
// allows it) whose plan the simulator finishes first, on the costs of an
// earlier run of the job when it carries one (--costs), estimated ones
// otherwise: the model replay uses, not a second one. Says why in the log
// and in run.json.
#include <fmt/format.h>

#include <limits>
#include <utility>
#include <vector>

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
  // together, in parallel (most of the time at thousands of ranks).
  std::vector<std::pair<const Policy*, PolicyPlan>> candidates;
  for (const Policy& candidate : policies()) {
    if (candidate.learns) continue;  // the candidates are the policies that do not choose
    candidates.emplace_back(&candidate, candidate.make_plan(request));
  }
  std::vector<const Plan*> plans;
  for (const auto& [policy, p] : candidates) plans.push_back(&p.plan);
  costs.precompute(plans);
  for (auto& [candidate, p] : candidates) {
    const double seconds = simulate(p.plan, costs, machine).seconds;
    predictions[std::string(candidate->name)] = {{"batch_size", p.batch_size},
                                                 {"predicted_seconds", seconds}};
    if (!chosen || seconds < best) {
      best = seconds;
      chosen = std::move(p);
      chosen_name = candidate->name;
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
