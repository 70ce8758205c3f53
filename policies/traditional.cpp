// A1, equation 1: R(*,1) C(1) R(*,2) C(2) ...; image i+1's renders wait for
// C(i), so every image pays for its own slowest rank.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_traditional(const PlanRequest& request) {
  return plan_largest_batch(request, 1, [](const PlanRequest& q, int) {
    return batched_plan(q, 1, true, [](PlanBuilder& b, const std::vector<int>& batch) {
      TaskId c = b.composite(batch[0]);
      b.write(0, batch);
      return c;
    });
  });
}

}  // namespace cinesched
