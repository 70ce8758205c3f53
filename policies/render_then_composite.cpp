// A2, equation 2: every rank renders all its sub-images, then C(1) ... C(n),
// after one barrier: no composite starts before every render of the batch
// is done, as the paper ran it. Under a budget, batches of k images run
// that way in turn.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_render_then_composite(const PlanRequest& request) {
  return plan_largest_batch(request, request.images, [](const PlanRequest& q, int k) {
    return batched_plan(q, k, true, [](PlanBuilder& b, const std::vector<int>& batch) {
      TaskId last = 0;
      for (std::size_t n = 0; n < batch.size(); ++n) {
        // Collectives run in plan order, so a barrier before the first is one before all.
        last = b.composite(batch[n], 0, n == 0 ? b.renders(batch) : std::vector<TaskId>{});
        b.write(0, std::vector<int>{batch[n]});
      }
      return last;
    });
  });
}

}  // namespace cinesched
