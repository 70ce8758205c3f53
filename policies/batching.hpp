#pragma once
/// @brief What the policies share: the batched plan shape and the batch size a budget allows.
#include <functional>
#include <optional>
#include <vector>

#include "policies/policy.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

class PlanBuilder;

/// Adds what follows the renders of one batch (composites, gathers,
/// writes) and returns the task the next batch's renders wait for.
using BatchTail = std::function<TaskId(PlanBuilder& builder, const std::vector<int>& batch)>;

/// The shape every policy shares: for each batch of k images, R(p,i) for
/// every image and rank, then `tail`. With `barriers`, a batch's renders
/// wait for the previous batch's tail, the one barrier per batch that
/// equations 1-4 assume; without, only the budget bounds the overlap.
Plan batched_plan(const PlanRequest& request, int k, bool barriers, const BatchTail& tail);

/// Builds a plan for batches of k images.
using BatchedPlanFn = std::function<Plan(const PlanRequest& request, int k)>;

/// The largest k in [1, max_k] whose plan fits the request's budget on every
/// rank, with that plan. Peak memory grows with k, so a binary search finds
/// it. Throws BudgetError, with both numbers, if not even k = 1 fits.
PolicyPlan plan_largest_batch(const PlanRequest& request, int max_k, const BatchedPlanFn& make);

/// The most bytes any rank holds when `plan` runs in its own order.
std::uint64_t plan_peak(const Plan& plan);

/// The batches of n images in batches of k (the last may be shorter).
std::vector<std::vector<int>> batches(int n, int k);

/// Owner of each image of `batch`: image i on rank i mod P.
std::vector<int> round_robin_owners(const std::vector<int>& batch, int ranks);

/// W tasks for a batch left on its owners: each owner writes what it holds.
void write_on_owners(PlanBuilder& builder, const std::vector<int>& batch);

}  // namespace cinesched
