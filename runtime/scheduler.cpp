#include "runtime/scheduler.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace cinesched {

Scheduler::Scheduler(const Plan& plan, int rank, std::uint64_t budget_bytes)
    : plan_(plan),
      rank_(rank),
      budget_(budget_bytes),
      need_(plan.tasks().size(), 0),
      pending_deps_(plan.tasks().size(), 0),
      admitted_(plan.tasks().size(), 0),
      ready_(plan.tasks().size(), 0),
      consumers_left_(plan.data().size(), 0) {
  plan.validate();
  const auto& tasks = plan.tasks();
  const auto& data = plan.data();
  // Each task's dependencies on this rank (producers of its inputs here and
  // its `after` edges), counted in one pass without a vector per task.
  // Repeated dependencies are dropped by a
  // scan of the task's own few, or through `seen` (seen[dep] == id) for a
  // wide fan-in, which would otherwise be quadratic.
  constexpr TaskId kNone = ~TaskId(0);
  constexpr std::size_t kScanLimit = 16;
  std::vector<TaskId> seen;
  TaskId scanned[kScanLimit];
  std::vector<std::pair<TaskId, TaskId>> edges;  // (dependency, dependent)
  participating_.reserve(tasks.size());
  for (TaskId id = 0; id < tasks.size(); ++id) {
    const Task& t = tasks[id];
    if (!t.runs_on(rank)) continue;
    participating_.push_back(id);
    if (t.collective()) collectives_.push_back(id);
    need_[id] = t.scratch_bytes;
    for (DataId out : t.outputs) {
      if (data[out].rank == rank) need_[id] += data[out].bytes;
    }
    if (need_[id] > budget_bytes) {
      throw BudgetError(fmt::format(
          "task '{}' alone needs {} on rank {} but the memory budget is {}", t.name,
          format_bytes(need_[id]), rank, format_bytes(budget_bytes)));
    }
    for (DataId in : t.inputs) {
      if (data[in].rank == rank) ++consumers_left_[in];
    }
    const bool wide = t.inputs.size() + t.after.size() > kScanLimit;
    if (wide && seen.empty()) seen.assign(tasks.size(), kNone);
    std::size_t count = 0;
    auto depend_on = [&](TaskId dep) {
      if (!tasks[dep].runs_on(rank)) return;
      if (wide) {
        if (seen[dep] == id) return;
        seen[dep] = id;
      } else {
        for (std::size_t i = 0; i < count; ++i) {
          if (scanned[i] == dep) return;
        }
        scanned[count] = dep;
      }
      ++count;
      edges.push_back({dep, id});
    };
    for (DataId in : t.inputs) {
      if (data[in].rank == rank) depend_on(plan.producer(in));
    }
    for (TaskId dep : t.after) depend_on(dep);
    pending_deps_[id] = int(count);
  }

  dependents_begin_.assign(tasks.size() + 1, 0);
  for (auto [dep, id] : edges) ++dependents_begin_[dep + 1];
  for (std::size_t i = 0; i < tasks.size(); ++i) dependents_begin_[i + 1] += dependents_begin_[i];
  dependents_.resize(edges.size());
  {
    std::vector<std::uint32_t> fill(dependents_begin_.begin(), dependents_begin_.end() - 1);
    for (auto [dep, id] : edges) dependents_[fill[dep]++] = id;
  }
  const std::uint64_t peak = plan.sequential_peak(rank);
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
  const Task& t = plan_.tasks()[id];
  if (!t.collective()) ready_local_.push(key(t.priority, id));
}

std::optional<TaskId> Scheduler::pop_local() {
  if (ready_local_.empty()) return std::nullopt;
  TaskId id = ~TaskId(ready_local_.top() & 0xffffffffu);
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
  const auto& data = plan_.data();
  auto release = [&](DataId item) {
    if (released.empty()) released.reserve(t.inputs.size() + t.outputs.size());
    bytes += data[item].bytes;
    released.push_back(item);
  };
  for (DataId in : t.inputs) {
    if (data[in].rank == rank_ && --consumers_left_[in] == 0) release(in);
  }
  for (DataId out : t.outputs) {
    if (data[out].rank == rank_ && consumers_left_[out] == 0) release(out);
  }
  budget_.release(bytes);
  ++finished_;
  for (std::uint32_t i = dependents_begin_[id]; i < dependents_begin_[id + 1]; ++i) {
    TaskId d = dependents_[i];
    if (--pending_deps_[d] == 0 && admitted_[d]) mark_ready(d);
  }
  admit();
  return released;
}

}  // namespace cinesched
