// A2, equation 2: every rank renders all its sub-images independently, then
// C(1) ... C(n). Under a budget, batches of k images run that way in turn.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_render_then_composite(const Job& job, int ranks) {
  return plan_largest_batch(job, ranks, job.images, [](const Job& j, int r, int k) {
    PlanBuilder b(j, r);
    std::optional<TaskId> previous;
    for (const auto& batch : batches(j.images, k)) {
      render_batch(b, batch, previous);
      for (int i : batch) {
        previous = b.composite(i);
        b.write(0, std::vector<int>{i});
      }
    }
    return b.take();
  });
}

}  // namespace cinesched
