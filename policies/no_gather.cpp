// A4, equation 4: A3 without the gather; each owner rank writes the images
// it holds, and rank 0 still writes the one data.csv that lists them all.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_no_gather(const Job& job, int ranks) {
  return plan_largest_batch(job, ranks, job.images, [](const Job& j, int r, int k) {
    PlanBuilder b(j, r);
    std::optional<TaskId> previous;
    for (const auto& batch : batches(j.images, k)) {
      render_batch(b, batch, previous);
      previous = b.multi_composite(batch, round_robin_owners(batch, r));
      write_on_owners(b, batch);
    }
    return b.take();
  });
}

}  // namespace cinesched
