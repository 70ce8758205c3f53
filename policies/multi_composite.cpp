// A3, equation 3: all renders, one multi-image composite of the batch, then
// a gather of the batch to rank 0.
#include "composite/registry.hpp"
#include "policies/batching.hpp"
#include "policies/paper_policies.hpp"
#include "tasks/plan_builder.hpp"

namespace cinesched {

namespace {

// With fewer images than members, every image is split among several
// ranks, so owners i mod P would receive nearly every pixel only to send it
// on to rank 0. With more, each owner composites most of its images in
// place and the gather moves each once; sending every part straight to rank
// 0 instead makes the other ranks composite into scratch, which measured 25 %
// slower at 2 ranks with 41 explorable images (docs/PERFORMANCE.md).
int schedule_members(const PlanRequest& request) {
  return compositor(request.compositor.algorithm)
      .schedule(request.ranks, request.compositor)
      .members();
}

}  // namespace

PolicyPlan plan_multi_composite(const PlanRequest& request) {
  const std::size_t members = std::size_t(schedule_members(request));
  return plan_largest_batch(request, request.images, [members](const PlanRequest& q, int k) {
    return batched_plan(q, k, true, [members](PlanBuilder& b, const std::vector<int>& batch) {
      const bool one_step = batch.size() < members;  // every part straight to rank 0
      const TaskId mc = b.multi_composite(batch, one_step ? std::vector<int>(batch.size(), 0)
                                                          : round_robin_owners(batch, b.ranks()));
      // Equation 3 counts G_b before the next batch; in one step MC is the gather.
      const TaskId last = one_step ? mc : b.gather(batch);
      b.write(0, batch);
      return last;
    });
  });
}

}  // namespace cinesched
