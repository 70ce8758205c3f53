#pragma once
/// @brief The plan functions behind the registry (policy.hpp).
#include <vector>

#include "policies/policy.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

PolicyPlan plan_traditional(const Job& job, int ranks);            // A1
PolicyPlan plan_render_then_composite(const Job& job, int ranks);  // A2
PolicyPlan plan_multi_composite(const Job& job, int ranks);        // A3
PolicyPlan plan_no_gather(const Job& job, int ranks);              // A4
PolicyPlan plan_render_composite_overlap(const Job& job, int ranks);
PolicyPlan plan_pipelined(const Job& job, int ranks);
PolicyPlan plan_adaptive(const Job& job, int ranks);

class PlanBuilder;
/// A4's batch tail: one multi-image composite onto the owners, who write.
TaskId composite_and_write_on_owners(PlanBuilder& builder, const std::vector<int>& batch);

}  // namespace cinesched
