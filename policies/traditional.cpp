// A1, equation 1: R(*,1) C(1) R(*,2) C(2) ...; image i+1's renders wait for
// C(i), so every image pays for its own slowest rank.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_traditional(const Job& job, int ranks) {
  return plan_largest_batch(job, ranks, 1, [](const Job& j, int r, int) {
    PlanBuilder b(j, r);
    std::optional<TaskId> previous;
    for (int i = 0; i < j.images; ++i) {
      render_batch(b, {i}, previous);
      previous = b.composite(i);
      b.write(0, std::vector<int>{i});
    }
    return b.take();
  });
}

}  // namespace cinesched
