#include "runtime/scheduler.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace cinesched {
namespace {

const RankShare& share_of(const Plan& plan, int rank) {
  if (rank < 0 || rank >= plan.ranks()) {
    throw PlanError(fmt::format("rank {} is outside the plan's {} ranks", rank, plan.ranks()));
  }
  return plan.share(rank);
}

}  // namespace

Scheduler::Scheduler(const Plan& plan, int rank, std::uint64_t budget_bytes)
    : plan_(plan),
      share_((plan.validate(), share_of(plan, rank))),
      rank_(rank),
      budget_(budget_bytes),
      locals_(std::uint32_t(share_.local_tasks.size())),
      collectives_(std::uint32_t(plan.collectives().size())) {
  build(plan.sequential_peak(rank));
}

Scheduler::Scheduler(const Plan& plan, int rank, std::uint64_t budget_bytes, Validated validated)
    : plan_(plan),
      share_(share_of(plan, rank)),
      rank_(rank),
      budget_(budget_bytes),
      locals_(std::uint32_t(share_.local_tasks.size())),
      collectives_(std::uint32_t(plan.collectives().size())) {
  build(validated.sequential_peak);
}

std::optional<std::uint32_t> Scheduler::next_in_plan_order(std::uint32_t local,
                                                           std::uint32_t collective) const {
  const bool any_local = local < locals_, any_collective = collective < collectives_;
  if (any_local &&
      (!any_collective || share_.local_tasks[local] < plan_.collectives()[collective])) {
    return local;
  }
  if (any_collective) return locals_ + collective;
  return std::nullopt;
}

void Scheduler::build(std::uint64_t sequential_peak) {
  const auto& data = plan_.data();
  const auto& refs = share_.collective_refs;
  const auto& links = plan_.collective_links();
  const std::uint32_t slots = locals_ + collectives_;
  need_.assign(slots, 0);
  pending_deps_.assign(slots, 0);
  read_.assign(share_.items, 0);
  refs_begin_.assign(collectives_ + 1, 0);
  for (const CollectiveRef& r : refs) ++refs_begin_[r.collective + 1];
  for (std::uint32_t c = 0; c < collectives_; ++c) refs_begin_[c + 1] += refs_begin_[c];

  // Each slot's dependencies on this rank (producers of its inputs here and
  // its `after` edges), counted in one pass without a vector per slot.
  // Repeated dependencies are dropped by a scan of the task's own few, or
  // through `seen` (seen[dep] == slot) for a wide fan-in, which would
  // otherwise be quadratic.
  constexpr std::uint32_t kNone = ~std::uint32_t(0);
  constexpr std::size_t kScanLimit = 16;
  std::vector<std::uint32_t> seen;
  std::uint32_t scanned[kScanLimit];
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;  // (dependency, dependent)
  std::size_t link = 0;  // into links, which are ordered by collective
  std::uint32_t local = 0, collective = 0;
  while (auto next = next_in_plan_order(local, collective)) {
    const std::uint32_t s = *next;
    const bool is_local = s < locals_;
    const Task& t = plan_.task(task_at(s));
    // A local task's items all live here; a collective's are its refs here.
    const std::uint32_t c = is_local ? 0 : collective;
    const std::uint32_t refs_begin = is_local ? 0 : refs_begin_[c];
    const std::uint32_t refs_end = is_local ? 0 : refs_begin_[c + 1];
    std::size_t links_end = link;
    if (!is_local) {
      while (links_end < links.size() && links[links_end].collective == c) ++links_end;
    }
    is_local ? ++local : ++collective;

    need_[s] = t.scratch_bytes;
    if (is_local) {
      for (DataId out : t.outputs) need_[s] += data[out].bytes;
    } else {
      for (std::uint32_t k = refs_begin; k < refs_end; ++k) {
        if (refs[k].kind == CollectiveRef::Kind::output) need_[s] += data[refs[k].id].bytes;
      }
    }
    if (need_[s] > budget_.limit()) {
      throw BudgetError(
          fmt::format("task '{}' alone needs {} on rank {} but the memory budget is {}", t.name,
                      format_bytes(need_[s]), rank_, format_bytes(budget_.limit())));
    }

    const std::size_t fan_in =
        is_local ? t.inputs.size() + t.after.size() : (refs_end - refs_begin) + (links_end - link);
    const bool wide = fan_in > kScanLimit;
    if (wide && seen.empty()) seen.assign(slots, kNone);
    std::size_t count = 0;
    auto depend_on = [&](TaskId dep_id) {
      const std::uint32_t dep = slot(dep_id);
      if (wide) {
        if (seen[dep] == s) return;
        seen[dep] = s;
      } else {
        for (std::size_t i = 0; i < count; ++i) {
          if (scanned[i] == dep) return;
        }
        scanned[count] = dep;
      }
      ++count;
      edges.push_back({dep, s});
    };
    if (is_local) {
      for (DataId in : t.inputs) depend_on(plan_.producer(in));
      for (TaskId dep : t.after) depend_on(dep);
    } else {
      for (std::uint32_t k = refs_begin; k < refs_end; ++k) {
        if (refs[k].kind == CollectiveRef::Kind::input) depend_on(plan_.producer(refs[k].id));
        if (refs[k].kind == CollectiveRef::Kind::after) depend_on(refs[k].id);
      }
      for (; link < links_end; ++link) depend_on(links[link].id);
    }
    pending_deps_[s] = int(count);
  }

  dependents_begin_.assign(slots + 1, 0);
  for (auto [dep, s] : edges) ++dependents_begin_[dep + 1];
  for (std::uint32_t i = 0; i < slots; ++i) dependents_begin_[i + 1] += dependents_begin_[i];
  dependents_.resize(edges.size());
  {
    std::vector<std::uint32_t> fill(dependents_begin_.begin(), dependents_begin_.end() - 1);
    for (auto [dep, s] : edges) dependents_[fill[dep]++] = s;
  }
  if (sequential_peak > budget_.limit()) {
    throw BudgetError(fmt::format(
        "the plan needs {} at once on rank {} in its own order but the memory budget is {}",
        format_bytes(sequential_peak), rank_, format_bytes(budget_.limit())));
  }
  admit();
}

void Scheduler::admit() {
  while (auto s = next_in_plan_order(admitted_locals_, admitted_collectives_)) {
    if (!budget_.try_reserve(need_[*s])) return;  // head of line waits; nobody overtakes it
    *s < locals_ ? ++admitted_locals_ : ++admitted_collectives_;
    if (pending_deps_[*s] == 0) mark_ready(*s);
  }
}

void Scheduler::mark_ready(std::uint32_t slot) {
  // A ready collective needs no mark: pop_collective() asks for admission
  // and dependencies of the next one only.
  if (slot < locals_) ready_local_.push(key(plan_.task(task_at(slot)).priority, slot));
}

std::optional<TaskId> Scheduler::pop_local() {
  if (ready_local_.empty()) return std::nullopt;
  const auto s = ~std::uint32_t(ready_local_.top() & 0xffffffffu);
  ready_local_.pop();
  return task_at(s);
}

std::optional<TaskId> Scheduler::pop_collective() {
  if (collectives_finished()) return std::nullopt;
  const std::uint32_t s = locals_ + next_collective_;
  if (!admitted(s) || pending_deps_[s] != 0) return std::nullopt;
  ++next_collective_;
  return task_at(s);
}

std::vector<DataId> Scheduler::finish(TaskId id) {
  const Task& t = plan_.task(id);
  const std::uint32_t s = slot(id);
  std::vector<DataId> released;
  std::uint64_t bytes = t.scratch_bytes;
  const auto& data = plan_.data();
  auto release = [&](DataId item) {
    bytes += data[item].bytes;
    released.push_back(item);
  };
  auto read = [&](DataId in) {
    if (++read_[plan_.item_position(in)] == plan_.consumers(in)) release(in);
  };
  auto produced = [&](DataId out) {
    if (plan_.consumers(out) == 0) release(out);
  };
  if (s < locals_) {
    for (DataId in : t.inputs) read(in);
    for (DataId out : t.outputs) produced(out);
  } else {
    const auto& refs = share_.collective_refs;
    const std::uint32_t c = s - locals_;
    for (std::uint32_t k = refs_begin_[c]; k < refs_begin_[c + 1]; ++k) {
      if (refs[k].kind == CollectiveRef::Kind::input) read(refs[k].id);
      if (refs[k].kind == CollectiveRef::Kind::output) produced(refs[k].id);
    }
  }
  budget_.release(bytes);
  ++finished_;
  for (std::uint32_t i = dependents_begin_[s]; i < dependents_begin_[s + 1]; ++i) {
    const std::uint32_t d = dependents_[i];
    if (--pending_deps_[d] == 0 && admitted(d)) mark_ready(d);
  }
  admit();
  return released;
}

}  // namespace cinesched
