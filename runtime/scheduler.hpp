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
/// Its state is as large as the rank's share of the plan (RankShare), not
/// the whole plan, so that one process can hold a Scheduler per rank of a
/// large run (the Simulator does).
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

  /// What a caller that runs many ranks of one plan checked once for all:
  /// plan.validate() passed, and this is the rank's plan.sequential_peaks().
  struct Validated {
    std::uint64_t sequential_peak;
  };
  /// Throws BudgetError if the plan cannot fit; does not validate again.
  Scheduler(const Plan& plan, int rank, std::uint64_t budget_bytes, Validated validated);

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
  bool all_finished() const { return finished_ == need_.size(); }
  bool collectives_finished() const { return next_collective_ == collectives_; }
  const MemoryBudget& budget() const { return budget_; }
  /// Bytes task `id` (one that runs on this rank) reserves here at admission.
  std::uint64_t reservation(TaskId id) const { return need_[slot(id)]; }
  int rank() const { return rank_; }

 private:
  // State is kept per slot, not per task of the plan, so that a rank's
  // scheduler is as large as its share: slots [0, locals_) are the rank's
  // local tasks, [locals_, locals_ + collectives_) the collectives, each in
  // plan order.
  std::uint32_t slot(TaskId id) const {
    return plan_.task(id).collective() ? locals_ + plan_.position(id) : plan_.position(id);
  }
  TaskId task_at(std::uint32_t slot) const {
    return slot < locals_ ? share_.local_tasks[slot] : plan_.collectives()[slot - locals_];
  }
  /// The next slot in plan order after `local` local tasks and `collective`
  /// collectives, if any is left.
  std::optional<std::uint32_t> next_in_plan_order(std::uint32_t local,
                                                  std::uint32_t collective) const;
  bool admitted(std::uint32_t slot) const {
    return slot < locals_ ? slot < admitted_locals_ : slot - locals_ < admitted_collectives_;
  }
  void build(std::uint64_t sequential_peak);
  void admit();
  void mark_ready(std::uint32_t slot);

  const Plan& plan_;
  const RankShare& share_;
  int rank_;
  MemoryBudget budget_;
  std::uint32_t locals_;       // local tasks on this rank
  std::uint32_t collectives_;  // collectives of the plan
  // Admission cursors: local tasks and collectives admitted so far, each a
  // prefix of its list; together a prefix of this rank's plan order.
  std::uint32_t admitted_locals_ = 0;
  std::uint32_t admitted_collectives_ = 0;
  std::uint32_t next_collective_ = 0;  // collectives started
  std::size_t finished_ = 0;
  std::vector<std::uint64_t> need_;              // per slot
  std::vector<int> pending_deps_;                // per slot
  std::vector<std::uint32_t> dependents_begin_;  // CSR: dependents of slot s are
  std::vector<std::uint32_t> dependents_;        // dependents_[begin[s], begin[s+1])
  std::vector<std::uint32_t> refs_begin_;        // per collective: its share_.collective_refs
  std::vector<std::uint32_t> read_;              // per item position here: readers finished
  // Ready local tasks as (priority, slot) packed into one key, so the heap
  // compares integers instead of reaching into the plan's tasks. Local slots
  // are in plan order, so ties go to the earlier task.
  static std::uint64_t key(int priority, std::uint32_t slot) {
    return (std::uint64_t(std::uint32_t(priority) ^ 0x80000000u) << 32) | std::uint32_t(~slot);
  }
  std::priority_queue<std::uint64_t> ready_local_;
};

}  // namespace cinesched
