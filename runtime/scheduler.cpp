#include "runtime/scheduler.hpp"

#include <fmt/format.h>

namespace cinesched {

Scheduler::Scheduler(const Plan& plan, int rank, std::uint64_t budget_bytes)
    : plan_(plan),
      rank_(rank),
      budget_(budget_bytes),
      need_(plan.tasks().size(), 0),
      pending_deps_(plan.tasks().size(), 0),
      dependents_(plan.tasks().size()),
      admitted_(plan.tasks().size(), 0),
      ready_(plan.tasks().size(), 0),
      consumers_left_(plan.data().size(), 0),
      ready_local_(ByPriority{&plan}) {
  plan.validate();
  const auto& tasks = plan.tasks();
  for (TaskId id = 0; id < tasks.size(); ++id) {
    const Task& t = tasks[id];
    if (!t.runs_on(rank)) continue;
    participating_.push_back(id);
    if (t.collective()) collectives_.push_back(id);
    need_[id] = t.scratch_bytes;
    for (DataId out : t.outputs) {
      if (plan.data()[out].rank == rank) need_[id] += plan.data()[out].bytes;
    }
    if (need_[id] > budget_bytes) {
      throw BudgetError(fmt::format(
          "task '{}' alone needs {} on rank {} but the memory budget is {}", t.name,
          format_bytes(need_[id]), rank, format_bytes(budget_bytes)));
    }
    for (DataId in : t.inputs) {
      if (plan.data()[in].rank == rank) ++consumers_left_[in];
    }
    for (TaskId dep : plan.dependencies(id, rank)) {
      ++pending_deps_[id];
      dependents_[dep].push_back(id);
    }
  }
  std::uint64_t peak = plan.sequential_peak(rank);
  if (peak > budget_bytes) {
    throw BudgetError(fmt::format(
        "the plan needs {} at once on rank {} in its own order but the memory budget is {}",
        format_bytes(peak), rank, format_bytes(budget_bytes)));
  }
  admit();
}

void Scheduler::admit() {
  while (next_admission_ < participating_.size()) {
    TaskId id = participating_[next_admission_];
    if (!budget_.try_reserve(need_[id])) return;  // head of line waits; nobody overtakes it
    admitted_[id] = 1;
    ++next_admission_;
    if (pending_deps_[id] == 0) mark_ready(id);
  }
}

void Scheduler::mark_ready(TaskId id) {
  ready_[id] = 1;
  if (!plan_.task(id).collective()) ready_local_.push(id);
}

std::optional<TaskId> Scheduler::pop_local() {
  if (ready_local_.empty()) return std::nullopt;
  TaskId id = ready_local_.top();
  ready_local_.pop();
  return id;
}

std::optional<TaskId> Scheduler::pop_collective() {
  if (collectives_finished()) return std::nullopt;
  TaskId id = collectives_[next_collective_];
  if (!ready_[id]) return std::nullopt;
  ++next_collective_;
  return id;
}

std::vector<DataId> Scheduler::finish(TaskId id) {
  const Task& t = plan_.task(id);
  std::vector<DataId> released;
  std::uint64_t bytes = t.scratch_bytes;
  for (DataId in : t.inputs) {
    if (plan_.data()[in].rank == rank_ && --consumers_left_[in] == 0) {
      bytes += plan_.data()[in].bytes;
      released.push_back(in);
    }
  }
  for (DataId out : t.outputs) {
    if (plan_.data()[out].rank == rank_ && consumers_left_[out] == 0) {
      bytes += plan_.data()[out].bytes;
      released.push_back(out);
    }
  }
  budget_.release(bytes);
  ++finished_;
  for (TaskId d : dependents_[id]) {
    if (--pending_deps_[d] == 0 && admitted_[d]) mark_ready(d);
  }
  admit();
  return released;
}

}  // namespace cinesched
