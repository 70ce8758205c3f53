// Beyond the paper (its future work): A4 in batches with no barrier between
// them, so the renders of batch b+1 run on the workers while the
// communication thread composites batch b. The budget alone bounds how far
// rendering runs ahead: the scheduler admits tasks in plan order only while
// their bytes fit, so the overlap is exactly what the budget allows.
#include <algorithm>

#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

namespace {

Plan pipelined_plan(const PlanRequest& request, int k) {
  return batched_plan(request, k, false, composite_and_write_on_owners);
}

}  // namespace

PolicyPlan plan_pipelined(const PlanRequest& request) {
  // At least four batches, so there is something to overlap; and batches
  // small enough that two of them fit the budget at once.
  int max_k = std::max(1, (request.images + 3) / 4);
  PlanRequest half = request;
  if (request.budget_bytes != kUnlimitedBytes) half.budget_bytes = request.budget_bytes / 2;
  PolicyPlan out = [&] {
    try {
      return plan_largest_batch(half, max_k, pipelined_plan);
    } catch (const BudgetError&) {
      return plan_largest_batch(request, 1, pipelined_plan);  // no room to overlap: k = 1
    }
  }();
  out.details["overlap"] = "renders of batch b+1 may run during the composite of batch b";
  return out;
}

}  // namespace cinesched
