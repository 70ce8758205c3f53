// A2, equation 2: every rank renders all its sub-images independently, then
// C(1) ... C(n). Under a budget, batches of k images run that way in turn.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_render_then_composite(const Job& job, int ranks) {
  return plan_largest_batch(job, ranks, job.images, [](const Job& j, int r, int k) {
    return batched_plan(j, r, k, true, [](PlanBuilder& b, const std::vector<int>& batch) {
      TaskId last = 0;
      for (int i : batch) {
        last = b.composite(i);
        b.write(0, std::vector<int>{i});
      }
      return last;
    });
  });
}

}  // namespace cinesched
