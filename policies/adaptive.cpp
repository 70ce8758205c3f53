// Beyond the paper: chooses the policy (and so the batch size the budget
// allows it) whose predicted time under equations (1)-(4) is least, from
// measured costs when the job carries them, estimated ones otherwise, and
// says why in the log and in run.json.
#include <fmt/format.h>

#include <limits>

#include "policies/cost_model.hpp"
#include "policies/paper_policies.hpp"

namespace cinesched {

PolicyPlan plan_adaptive(const Job& job, int ranks) {
  const CostTable costs = job_costs(job, ranks);
  struct Candidate {
    const char* name;
    PolicyPlan (*make)(const Job&, int);
  };
  const Candidate candidates[] = {{"traditional", plan_traditional},
                                  {"render-then-composite", plan_render_then_composite},
                                  {"multi-composite", plan_multi_composite},
                                  {"no-gather", plan_no_gather},
                                  {"pipelined", plan_pipelined}};
  nlohmann::ordered_json predictions;
  double best = std::numeric_limits<double>::infinity();
  std::optional<PolicyPlan> chosen;
  std::string chosen_name;
  for (const Candidate& c : candidates) {
    PolicyPlan p = c.make(job, ranks);
    double seconds = predict_seconds(c.name, costs, p.batch_size);
    predictions[c.name] = {{"batch_size", p.batch_size}, {"predicted_seconds", seconds}};
    if (!chosen || seconds < best) {
      best = seconds;
      chosen = std::move(p);
      chosen_name = c.name;
    }
  }
  chosen->details["chosen_policy"] = chosen_name;
  chosen->details["costs"] = costs.measured ? "measured" : "estimated";
  chosen->details["why"] = fmt::format("{} has the least predicted time, {:.3f} s, from {} costs",
                                       chosen_name, best, costs.measured ? "measured" : "estimated");
  chosen->details["predictions"] = predictions;
  return std::move(*chosen);
}

}  // namespace cinesched
