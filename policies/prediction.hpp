#pragma once
/// @brief Predicting policies from a recorded run: the one engine behind
/// `replay`, `adaptive` and the study's simulated cells.
///
/// A MeasuredRun's costs (a trace, a run.json, a synth-trace file or an
/// estimate) drive each policy's plan through the simulator on the machine
/// the run describes; collectives are costed by an ImageCostModel on a
/// NetworkModel.
///
/// Example:
///   MeasuredRun run = read_measured_run("a1-trace.json", std::nullopt);
///   const NetworkModel net = default_network(run);
///   const ImageCostModel costs(run, net);
///   for (const Policy& p : policies()) {
///     Prediction r = predict(p, run, costs);
///     fmt::print("{} {:.3f} s\n", p.name, r.result.seconds);
///   }
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runtime/observer.hpp"
#include "runtime/simulator.hpp"
#include "tasks/image_cost_model.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

/// The network replaying `run` assumes when none is named: the paper's
/// machine (gemini) for a synth-trace; this node's (shared-memory), fitted to
/// the collectives the run measured when the plan that ran can be rebuilt
/// (its policy is known and does not learn), for a trace or a run.json.
/// `note` (optional) gets a line saying which and what was fitted.
NetworkModel default_network(const MeasuredRun& run, std::string* note = nullptr);

/// The machine of `run`: its threads and cores per rank, under its job's budget.
SimulatedMachine machine_of(const MeasuredRun& run);

struct Prediction {
  PolicyPlan plan;
  SimulationResult result;
};

/// `policy`'s plan for run.job on run.ranks ranks, simulated on `costs`
/// (made of `run`). A learning policy (adaptive) chooses on `run` itself.
/// Throws what make_plan and simulate throw (BudgetError, PlanError,
/// std::invalid_argument).
Prediction predict(const Policy& policy, const MeasuredRun& run, const ImageCostModel& costs,
                   std::vector<Observer*> observers = {});

/// A prediction as `replay --json` prints it: policy, paper_algorithm,
/// batch_size, predicted, source, network, ranks, images, image_type,
/// resolution, workload, camera, total_seconds, render_seconds,
/// composite_seconds, gather_seconds, write_seconds (each the busiest
/// rank's), peak_reserved_bytes, and policy_details.chosen_policy for a
/// learning policy.
nlohmann::ordered_json prediction_summary(const Policy& policy, const MeasuredRun& run,
                                          const Prediction& prediction,
                                          const NetworkModel& network);

/// Sets every summary's speedup_over_traditional to the first one's
/// total_seconds over its own (0 where a total is 0).
void add_speedups(std::vector<nlohmann::ordered_json>& summaries);

}  // namespace cinesched
