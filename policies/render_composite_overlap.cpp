// Beyond the paper: A2 without its barrier. C(i) starts as soon as every
// rank has rendered image i, while the renders of later images go on, so
// compositing hides behind rendering where a rank has a core to spare.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_render_composite_overlap(const PlanRequest& request) {
  return plan_largest_batch(request, request.images, [](const PlanRequest& q, int k) {
    return batched_plan(q, k, true, [](PlanBuilder& b, const std::vector<int>& batch) {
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
