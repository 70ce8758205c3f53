// A4, equation 4: A3 without the gather; each owner rank writes the images
// it holds, and rank 0 still writes the one data.csv that lists them all.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

// A4's batch, shared with pipelined: composite onto the owners, write there.
TaskId composite_and_write_on_owners(PlanBuilder& b, const std::vector<int>& batch) {
  TaskId mc = b.multi_composite(batch, round_robin_owners(batch, b.ranks()));
  write_on_owners(b, batch);
  return mc;
}

PolicyPlan plan_no_gather(const PlanRequest& request) {
  return plan_largest_batch(request, request.images, [](const PlanRequest& q, int k) {
    return batched_plan(q, k, true, composite_and_write_on_owners);
  });
}

}  // namespace cinesched
