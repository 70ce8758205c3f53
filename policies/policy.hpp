#pragma once
/// @brief Policy: a named value that turns a Job into a Plan.
///
/// Policies are pure: no MPI, no rendering; the executor never learns which
/// policy made a plan. Every policy honours the job's memory budget by
/// choosing a batch size whose plan fits (Plan::sequential_peak).
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/plan.hpp"
#include "tasks/job.hpp"

namespace cinesched {

struct PolicyPlan {
  Plan plan;
  int batch_size = 0;  // images per batch (n when unbatched)
  nlohmann::ordered_json details;  // why the policy chose what it chose (run.json)
};

struct Policy {
  std::string_view name;       // the --policy spelling
  std::string_view paper_name; // "A1".."A4", or "" beyond the paper
  std::string_view summary;
  PolicyPlan (*make_plan)(const Job& job, int ranks);
};

/// Every policy, in the order the speed-up table lists them (A1 first).
const std::vector<Policy>& policies();
/// Throws std::invalid_argument naming the allowed names if unknown.
const Policy& find_policy(std::string_view name);
/// "traditional, render-then-composite, ..." for messages and --help.
std::string policy_names();

}  // namespace cinesched
