#pragma once
/// @brief Scheduler: the state machine of one rank's share of a Plan.
///
/// Admission reserves a task's outputs and scratch in the plan's order and
/// never lets a later task overtake an earlier one that does not fit. That
/// rule makes the budget deadlock-free: memory held beyond what the
/// sequential order would hold belongs to admitted tasks, which need nothing
/// more to finish, so a waiting task is admitted once they do. Plans whose
/// sequential peak exceeds the budget are refused up front (BudgetError).
///
/// Not thread-safe: the Executor serialises calls; tests drive it directly.
#include <cstdint>
#include <optional>
#include <queue>
#include <vector>

#include "runtime/memory_budget.hpp"
#include "runtime/plan.hpp"

namespace cinesched {

class Scheduler {
 public:
  /// Throws PlanError if the plan is invalid, BudgetError if it cannot fit.
  Scheduler(const Plan& plan, int rank, std::uint64_t budget_bytes);

  /// The highest-priority local task that is admitted and whose dependencies
  /// finished (ties: plan order), marked started; nullopt if none.
  std::optional<TaskId> pop_local();
  /// The next collective in plan order if it may start now, marked started.
  std::optional<TaskId> pop_collective();
  /// Marks a started task finished: releases its scratch and every item
  /// whose last consumer on this rank it was. Returns the released items.
  std::vector<DataId> finish(TaskId id);

  /// Local tasks that pop_local() would hand out.
  std::size_t ready_locals() const { return ready_local_.size(); }
  bool all_finished() const { return finished_ == participating_.size(); }
  bool collectives_finished() const { return next_collective_ == collectives_.size(); }
  const MemoryBudget& budget() const { return budget_; }
  /// Bytes task `id` reserves on this rank at admission.
  std::uint64_t reservation(TaskId id) const { return need_[id]; }
  int rank() const { return rank_; }

 private:
  void admit();
  void mark_ready(TaskId id);

  const Plan& plan_;
  int rank_;
  MemoryBudget budget_;
  std::vector<TaskId> participating_;  // tasks that run on this rank, plan order
  std::vector<TaskId> collectives_;    // collectives, plan order
  std::size_t next_admission_ = 0;     // index into participating_
  std::size_t next_collective_ = 0;    // index into collectives_
  std::size_t finished_ = 0;
  std::vector<std::uint64_t> need_;    // per task
  std::vector<int> pending_deps_;      // per task
  std::vector<std::uint32_t> dependents_begin_;  // CSR: dependents of t are
  std::vector<TaskId> dependents_;                // dependents_[begin[t], begin[t+1])
  std::vector<char> admitted_, ready_;
  std::vector<int> consumers_left_;    // per item on this rank
  // Ready local tasks as (priority, plan order) packed into one key, so the
  // heap compares integers instead of reaching into the plan's tasks.
  static std::uint64_t key(int priority, TaskId id) {
    return (std::uint64_t(std::uint32_t(priority) ^ 0x80000000u) << 32) | std::uint32_t(~id);
  }
  std::priority_queue<std::uint64_t> ready_local_;
};

}  // namespace cinesched
