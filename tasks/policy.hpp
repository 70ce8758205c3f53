#pragma once
/// @brief Policy: a named value that turns a PlanRequest into a Plan.
///
/// Policies are pure: no MPI, no rendering; the executor never learns which
/// policy made a plan. Every policy honours the request's memory budget by
/// choosing a batch size whose plan fits (Plan::sequential_peak). It plans
/// from a PlanRequest (tasks/plan_request.hpp), not from the CLI's Job. The
/// policies themselves and their registry are in policies/policy.hpp, what
/// a policy returns in tasks/policy_plan.hpp; what a policy is lives here,
/// so that the Session (session/session.hpp) takes one as a value.
#include <string_view>

namespace cinesched {

struct PlanRequest;
struct PolicyPlan;

struct Policy {
  std::string_view name;        // the --policy spelling
  std::string_view paper_name;  // "A1".."A4", or "" beyond the paper
  std::string_view summary;
  PolicyPlan (*make_plan)(const PlanRequest& request) = nullptr;
  /// Its plan depends on the costs in request.measured: a Session that runs it
  /// measures every step and plans the next one from them.
  bool learns = false;
};

}  // namespace cinesched
