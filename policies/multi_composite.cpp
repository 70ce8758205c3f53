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
bool parts_straddle_images(const Job& job, int ranks, std::size_t images) {
  const SwapSchedule s = compositor(job.compositor.algorithm).schedule(ranks, job.compositor);
  return images < std::size_t(s.members());
}

}  // namespace

PolicyPlan plan_multi_composite(const Job& job, int ranks) {
  return plan_largest_batch(job, ranks, job.images, [](const Job& j, int r, int k) {
    return batched_plan(j, r, k, true, [&j, r](PlanBuilder& b, const std::vector<int>& batch) {
      if (parts_straddle_images(j, r, batch.size())) {
        // One step: every part goes straight to rank 0, the gather's place.
        TaskId mc = b.multi_composite(batch, std::vector<int>(batch.size(), 0));
        b.write(0, batch);
        return mc;
      }
      b.multi_composite(batch, round_robin_owners(batch, r));
      TaskId gather = b.gather(batch);  // equation 3 counts G_b before the next batch
      b.write(0, batch);
      return gather;
    });
  });
}

}  // namespace cinesched
