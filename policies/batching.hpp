#pragma once
/// @brief Batch-size choice under a memory budget, shared by the policies.
#include <functional>
#include <optional>
#include <vector>

#include "policies/policy.hpp"

namespace cinesched {

/// Builds a plan for batches of k images.
using BatchedPlanFn = std::function<Plan(const Job& job, int ranks, int k)>;

/// The largest k in [1, max_k] whose plan fits the job's budget on every
/// rank, with that plan. Peak memory grows with k, so a binary search finds
/// it. Throws BudgetError, with both numbers, if not even k = 1 fits.
PolicyPlan plan_largest_batch(const Job& job, int ranks, int max_k, const BatchedPlanFn& make);

/// The most bytes any rank holds when `plan` runs in its own order.
std::uint64_t plan_peak(const Plan& plan);

/// The batches [first, last) of n images in batches of k.
std::vector<std::vector<int>> batches(int n, int k);

}  // namespace cinesched

namespace cinesched {

class PlanBuilder;

/// R(p,i) for every image of `batch` and every rank; each waits for
/// `previous` when set: the barrier between batches that equations 1-4 assume.
void render_batch(PlanBuilder& builder, const std::vector<int>& batch,
                  std::optional<TaskId> previous);

/// Owner of each image of `batch`: image i on rank i mod P.
std::vector<int> round_robin_owners(const std::vector<int>& batch, int ranks);

/// W tasks for a batch left on its owners: each owner writes what it holds.
void write_on_owners(PlanBuilder& builder, const std::vector<int>& batch);

}  // namespace cinesched
