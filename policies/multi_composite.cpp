// A3, equation 3: all renders, one multi-image composite of the batch (image
// i ends on rank i mod P), then a gather of the batch to rank 0.
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

PolicyPlan plan_multi_composite(const Job& job, int ranks) {
  return plan_largest_batch(job, ranks, job.images, [](const Job& j, int r, int k) {
    return batched_plan(j, r, k, true, [r](PlanBuilder& b, const std::vector<int>& batch) {
      b.multi_composite(batch, round_robin_owners(batch, r));
      TaskId gather = b.gather(batch);  // equation 3 counts G_b before the next batch
      b.write(0, batch);
      return gather;
    });
  });
}

}  // namespace cinesched
