#pragma once
/// @brief The plan functions behind the registry (policy.hpp).
#include <vector>

#include "policies/policy.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

PolicyPlan plan_traditional(const PlanRequest& request);            // A1
PolicyPlan plan_render_then_composite(const PlanRequest& request);  // A2
PolicyPlan plan_multi_composite(const PlanRequest& request);        // A3
PolicyPlan plan_no_gather(const PlanRequest& request);              // A4
PolicyPlan plan_render_composite_overlap(const PlanRequest& request);
PolicyPlan plan_pipelined(const PlanRequest& request);
PolicyPlan plan_adaptive(const PlanRequest& request);

class PlanBuilder;
/// A4's batch tail: one multi-image composite onto the owners, who write.
TaskId composite_and_write_on_owners(PlanBuilder& builder, const std::vector<int>& batch);

}  // namespace cinesched
