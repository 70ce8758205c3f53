#include "policies/batching.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace cinesched {

std::uint64_t plan_peak(const Plan& plan) {
  std::uint64_t peak = 0;
  for (int r = 0; r < plan.ranks(); ++r) peak = std::max(peak, plan.sequential_peak(r));
  return peak;
}

std::vector<std::vector<int>> batches(int n, int k) {
  std::vector<std::vector<int>> out;
  for (int first = 0; first < n; first += k) {
    std::vector<int> b;
    for (int i = first; i < std::min(n, first + k); ++i) b.push_back(i);
    out.push_back(std::move(b));
  }
  return out;
}

PolicyPlan plan_largest_batch(const Job& job, int ranks, int max_k, const BatchedPlanFn& make) {
  max_k = std::clamp(max_k, 1, std::max(1, job.images));
  Plan best = make(job, ranks, 1);
  std::uint64_t one = plan_peak(best);
  if (one > job.budget_bytes) {
    throw BudgetError(fmt::format(
        "the memory budget of {} per rank is below what one image needs in flight: {} "
        "({}x{} {} image of {} plus compositing scratch)",
        format_bytes(job.budget_bytes), format_bytes(one), job.width, job.height,
        to_string(job.type), format_bytes(job.image_bytes())));
  }
  int lo = 1, hi = max_k;
  while (lo < hi) {
    int mid = lo + (hi - lo + 1) / 2;
    Plan candidate = make(job, ranks, mid);
    if (plan_peak(candidate) <= job.budget_bytes) {
      lo = mid;
      best = std::move(candidate);
    } else {
      hi = mid - 1;
    }
  }
  PolicyPlan out{std::move(best), lo, {}};
  out.details["batch_size"] = lo;
  out.details["batches"] = (job.images + lo - 1) / lo;
  out.details["plan_peak_bytes"] = plan_peak(out.plan);
  return out;
}

}  // namespace cinesched

#include "tasks/plan_builder.hpp"

namespace cinesched {

Plan batched_plan(const Job& job, int ranks, int k, bool barriers, const BatchTail& tail) {
  PlanBuilder builder(job, ranks);
  std::optional<TaskId> previous;
  for (const auto& batch : batches(job.images, k)) {
    std::vector<TaskId> after;
    if (barriers && previous) after.push_back(*previous);
    for (int i : batch) {
      for (int p = 0; p < ranks; ++p) builder.render(p, i, after);
    }
    previous = tail(builder, batch);
  }
  return builder.take();
}

std::vector<int> round_robin_owners(const std::vector<int>& batch, int ranks) {
  std::vector<int> owners;
  for (int i : batch) owners.push_back(i % ranks);
  return owners;
}

void write_on_owners(PlanBuilder& builder, const std::vector<int>& batch) {
  for (int p = 0; p < builder.ranks(); ++p) {
    std::vector<int> mine;
    for (int i : batch) {
      if (builder.image_rank(i) == p) mine.push_back(i);
    }
    if (!mine.empty()) builder.write(p, mine);
  }
}

}  // namespace cinesched
