#include "policies/batching.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace cinesched {

std::uint64_t plan_peak(const Plan& plan) {
  const std::vector<std::uint64_t> peaks = plan.sequential_peaks();  // one pass for every rank
  return peaks.empty() ? 0 : *std::max_element(peaks.begin(), peaks.end());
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

PolicyPlan plan_largest_batch(const PlanRequest& request, int max_k, const BatchedPlanFn& make) {
  max_k = std::clamp(max_k, 1, std::max(1, request.images));
  auto chosen = [&](Plan plan, int k, std::uint64_t peak) {
    PolicyPlan out{std::move(plan), k, {}};
    out.details["batch_size"] = k;
    out.details["batches"] = (request.images + k - 1) / k;
    out.details["plan_peak_bytes"] = peak;
    return out;
  };
  // Without a binding budget the largest batch fits: one plan, not a search
  // (at 4096 ranks a plan takes a good part of a second to build).
  Plan largest = make(request, max_k);
  if (const std::uint64_t peak = plan_peak(largest); peak <= request.budget_bytes) {
    return chosen(std::move(largest), max_k, peak);
  }
  Plan best = make(request, 1);
  std::uint64_t one = plan_peak(best);
  if (one > request.budget_bytes) {
    throw BudgetError(
        fmt::format("the memory budget of {} per rank is below what one image needs in flight: {} "
                    "({}x{} {} image of {} plus compositing scratch)",
                    format_bytes(request.budget_bytes), format_bytes(one), request.width,
                    request.height, to_string(request.type), format_bytes(request.image_bytes())));
  }
  int lo = 1, hi = max_k - 1;
  std::uint64_t best_peak = one;
  while (lo < hi) {
    int mid = lo + (hi - lo + 1) / 2;
    Plan candidate = make(request, mid);
    if (const std::uint64_t peak = plan_peak(candidate); peak <= request.budget_bytes) {
      lo = mid;
      best = std::move(candidate);
      best_peak = peak;
    } else {
      hi = mid - 1;
    }
  }
  return chosen(std::move(best), lo, best_peak);
}

}  // namespace cinesched

#include "tasks/plan_builder.hpp"

namespace cinesched {

Plan batched_plan(const PlanRequest& request, int k, bool barriers, const BatchTail& tail) {
  PlanBuilder builder(request);
  std::optional<TaskId> previous;
  for (const auto& batch : batches(request.images, k)) {
    std::vector<TaskId> after;
    if (barriers && previous) after.push_back(*previous);
    for (int i : batch) {
      for (int p = 0; p < request.ranks; ++p) builder.render(p, i, after);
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
