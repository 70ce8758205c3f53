#include "runtime/plan.hpp"

#include <algorithm>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

namespace cinesched {
namespace {

constexpr TaskId kNoTask = std::numeric_limits<TaskId>::max();
constexpr std::uint32_t kNoPosition = std::numeric_limits<std::uint32_t>::max();

std::string where(const Task& t) {
  return t.collective() ? std::string("collective") : "rank " + std::to_string(t.rank);
}

}  // namespace

Plan::Plan(int ranks) : ranks_(ranks) {
  if (ranks < 1) throw PlanError("a plan needs at least one rank, got " + std::to_string(ranks));
  shares_.resize(std::size_t(ranks));
}

DataId Plan::add_data(std::string name, int rank, std::uint64_t bytes) {
  const bool placed = rank >= 0 && rank < ranks_;
  item_position_.push_back(placed ? shares_[rank].items++ : kNoPosition);
  data_.push_back({std::move(name), rank, bytes});
  producer_.push_back(kNoTask);
  consumers_.push_back(0);
  return DataId(data_.size() - 1);
}

TaskId Plan::add_task(Task task) {
  auto id = TaskId(tasks_.size());
  for (DataId out : task.outputs) {
    if (out < producer_.size() && producer_[out] == kNoTask) producer_[out] = id;
  }
  for (DataId in : task.inputs) {
    if (in < consumers_.size()) ++consumers_[in];
  }
  index(id, task);
  tasks_.push_back(std::move(task));
  return id;
}

void Plan::index(TaskId id, const Task& task) {
  if (!task.collective()) {
    const bool placed = task.rank >= 0 && task.rank < ranks_;
    position_.push_back(placed ? std::uint32_t(shares_[task.rank].local_tasks.size())
                               : kNoPosition);
    if (placed) shares_[task.rank].local_tasks.push_back(id);
    return;
  }
  // A collective is indexed on each rank by what it touches there only: at
  // thousands of ranks, a rank that scanned every input of every collective
  // would cost ranks x inputs, the whole plan over again per rank.
  const auto c = std::uint32_t(collectives_.size());
  position_.push_back(c);
  collectives_.push_back(id);
  auto item_ref = [&](DataId item, CollectiveRef::Kind kind) {
    if (item >= data_.size() || item_position_[item] == kNoPosition) return;
    shares_[data_[item].rank].collective_refs.push_back({c, kind, item});
  };
  for (DataId in : task.inputs) item_ref(in, CollectiveRef::Kind::input);
  for (DataId out : task.outputs) item_ref(out, CollectiveRef::Kind::output);
  for (TaskId dep : task.after) {
    if (dep >= id) continue;  // a forward edge; validate() refuses it
    const Task& d = tasks_[dep];
    if (d.collective()) {
      collective_links_.push_back({c, CollectiveRef::Kind::after, dep});
    } else if (position_[dep] != kNoPosition) {
      shares_[d.rank].collective_refs.push_back({c, CollectiveRef::Kind::after, dep});
    }
  }
}

TaskId Plan::producer(DataId id) const { return producer_.at(id); }

void Plan::validate() const {
  // Messages are built only on the error path: this runs on every
  // Scheduler construction, so for 10^5 tasks it must cost little per task.
  auto me = [&](const Task& t) { return "task '" + t.name + "' (" + where(t) + ")"; };
  std::vector<char> produced(data_.size(), 0);
  for (const DataItem& d : data_) {
    if (d.rank < 0 || d.rank >= ranks_) {
      throw PlanError("item '" + d.name + "' lives on rank " + std::to_string(d.rank) +
                      ", outside [0, " + std::to_string(ranks_) + ")");
    }
  }
  // The first dependency that does not precede its dependent, if any; its
  // error comes only after every per-task check and after the cycle check.
  TaskId forward_at = kNoTask, forward_dep = kNoTask;
  auto note_forward = [&](TaskId id, TaskId dep) {
    if (dep >= id && forward_at == kNoTask) {
      forward_at = id;
      forward_dep = dep;
    }
  };
  for (TaskId id = 0; id < tasks_.size(); ++id) {
    const Task& t = tasks_[id];
    if (!t.collective() && (t.rank < 0 || t.rank >= ranks_)) {
      throw PlanError(me(t) + ": rank must be in [0, " + std::to_string(ranks_) +
                      ") or collective");
    }
    for (DataId out : t.outputs) {
      if (out >= data_.size())
        throw PlanError(me(t) + ": output id " + std::to_string(out) + " unknown");
      if (produced[out]) {
        throw PlanError(me(t) + ": item '" + data_[out].name + "' already has a producer");
      }
      produced[out] = 1;
      if (producer_[out] != id) {
        throw PlanError(me(t) + ": item '" + data_[out].name +
                        "' was added after its producer; add items before the tasks that use them");
      }
      if (!t.runs_on(data_[out].rank)) {
        throw PlanError(me(t) + ": produces item '" + data_[out].name + "' on rank " +
                        std::to_string(data_[out].rank) + " where it does not run");
      }
    }
    for (DataId in : t.inputs) {
      if (in >= data_.size())
        throw PlanError(me(t) + ": input id " + std::to_string(in) + " unknown");
      if (producer_[in] == kNoTask) {
        throw PlanError(me(t) + ": input '" + data_[in].name + "' is never produced");
      }
      if (!t.runs_on(data_[in].rank)) {
        throw PlanError(me(t) + ": reads item '" + data_[in].name + "' on rank " +
                        std::to_string(data_[in].rank) + " where it does not run");
      }
      note_forward(id, producer_[in]);
    }
    for (TaskId dep : t.after) {
      if (dep >= tasks_.size()) {
        throw PlanError(me(t) + ": depends on unknown task " + std::to_string(dep));
      }
      const Task& d = tasks_[dep];
      if (!t.collective() && !d.collective() && d.rank != t.rank) {
        throw PlanError(me(t) + ": depends on '" + d.name + "' on rank " + std::to_string(d.rank) +
                        "; data crosses ranks only through collectives");
      }
      note_forward(id, dep);
    }
  }

  // If every dependency precedes its dependent the plan order is a
  // topological order and there is no cycle: the common case needs no graph.
  if (forward_at == kNoTask) return;

  // Cycles first (Kahn), so a cycle is reported as one rather than as an
  // ordering mistake.
  auto each_dep = [&](TaskId id, auto&& fn) {
    for (DataId in : tasks_[id].inputs) fn(producer_[in]);
    for (TaskId dep : tasks_[id].after) fn(dep);
  };
  std::vector<int> indegree(tasks_.size(), 0);
  std::vector<std::vector<TaskId>> succ(tasks_.size());
  for (TaskId id = 0; id < tasks_.size(); ++id) {
    each_dep(id, [&](TaskId dep) {
      succ[dep].push_back(id);
      ++indegree[id];
    });
  }
  std::vector<TaskId> ready;
  for (TaskId id = 0; id < tasks_.size(); ++id) {
    if (indegree[id] == 0) ready.push_back(id);
  }
  std::size_t seen = 0;
  while (!ready.empty()) {
    TaskId id = ready.back();
    ready.pop_back();
    ++seen;
    for (TaskId s : succ[id]) {
      if (--indegree[s] == 0) ready.push_back(s);
    }
  }
  if (seen != tasks_.size()) {
    std::string names;
    for (TaskId id = 0; id < tasks_.size(); ++id) {
      if (indegree[id] > 0) names += (names.empty() ? "'" : ", '") + tasks_[id].name + "'";
    }
    throw PlanError("the plan has a cycle through tasks " + names);
  }
  throw PlanError("task '" + tasks_[forward_at].name + "' depends on '" + tasks_[forward_dep].name +
                  "', which comes later; add tasks in an order that respects dependencies");
}

std::uint64_t Plan::sequential_peak(int rank) const {
  const RankShare& share = shares_.at(rank);
  const auto& refs = share.collective_refs;
  std::vector<std::uint32_t> read(share.items, 0);  // by item position: readers done so far
  std::uint64_t held = 0, peak = 0;
  // Reserve `need` and drop the scratch after; `each_item(fn)` walks the
  // task's items on this rank as (item, input?).
  auto run = [&](std::uint64_t scratch, auto&& each_item) {
    std::uint64_t need = scratch;
    each_item([&](DataId item, bool input) {
      if (!input) need += data_[item].bytes;
    });
    held += need;
    peak = std::max(peak, held);
    held -= scratch;
    each_item([&](DataId item, bool input) {
      const bool last =
          input ? ++read[item_position_[item]] == consumers_[item] : consumers_[item] == 0;
      if (last) held -= data_[item].bytes;
    });
  };
  // Local tasks and collectives merged back into plan order.
  std::size_t local = 0, c = 0, ref = 0;
  while (local < share.local_tasks.size() || c < collectives_.size()) {
    const bool take_local =
        c == collectives_.size() ||
        (local < share.local_tasks.size() && share.local_tasks[local] < collectives_[c]);
    if (take_local) {
      const Task& t = tasks_[share.local_tasks[local++]];
      // The checks keep a plan not yet validated inside this rank's items.
      auto here = [&](DataId item) { return item < data_.size() && data_[item].rank == rank; };
      run(t.scratch_bytes, [&](auto&& fn) {
        for (DataId in : t.inputs) {
          if (here(in)) fn(in, true);
        }
        for (DataId out : t.outputs) {
          if (here(out)) fn(out, false);
        }
      });
    } else {
      const std::size_t begin = ref;
      while (ref < refs.size() && refs[ref].collective == c) ++ref;
      run(tasks_[collectives_[c++]].scratch_bytes, [&](auto&& fn) {
        for (std::size_t k = begin; k < ref; ++k) {
          if (refs[k].kind != CollectiveRef::Kind::after) {
            fn(refs[k].id, refs[k].kind == CollectiveRef::Kind::input);
          }
        }
      });
    }
  }
  return peak;
}

std::vector<std::uint64_t> Plan::sequential_peaks() const {
  // Each rank costs its share, so all of them together cost the plan once
  // plus ranks x collectives.
  std::vector<std::uint64_t> peaks(ranks_);
  for (int r = 0; r < ranks_; ++r) peaks[r] = sequential_peak(r);
  return peaks;
}

std::string Plan::to_json() const {
  nlohmann::ordered_json j;
  j["ranks"] = ranks_;
  auto& items = j["data"] = nlohmann::ordered_json::array();
  for (DataId id = 0; id < data_.size(); ++id) {
    items.push_back({{"id", id},
                     {"name", data_[id].name},
                     {"rank", data_[id].rank},
                     {"bytes", data_[id].bytes}});
  }
  auto& tasks = j["tasks"] = nlohmann::ordered_json::array();
  for (TaskId id = 0; id < tasks_.size(); ++id) {
    const Task& t = tasks_[id];
    nlohmann::ordered_json jt{{"id", id}, {"kind", t.kind}, {"name", t.name}};
    if (t.collective()) {
      jt["placement"] = "collective";
    } else {
      jt["placement"] = "rank";
      jt["rank"] = t.rank;
    }
    jt["inputs"] = t.inputs;
    jt["outputs"] = t.outputs;
    jt["after"] = t.after;
    jt["scratch_bytes"] = t.scratch_bytes;
    jt["priority"] = t.priority;
    jt["args"] = t.args;
    tasks.push_back(std::move(jt));
  }
  return j.dump(2);
}

std::string Plan::to_dot() const {
  std::ostringstream os;
  os << "digraph plan {\n  rankdir=LR;\n  node [shape=box, fontname=\"monospace\"];\n";
  for (TaskId id = 0; id < tasks_.size(); ++id) {
    const Task& t = tasks_[id];
    os << "  t" << id << " [label=\"" << t.name << "\\n"
       << where(t) << "\"" << (t.collective() ? ", style=filled, fillcolor=lightblue" : "")
       << "];\n";
  }
  for (TaskId id = 0; id < tasks_.size(); ++id) {
    for (DataId in : tasks_[id].inputs) {
      if (producer_[in] == kNoTask) continue;
      os << "  t" << producer_[in] << " -> t" << id << " [label=\"" << data_[in].name << "\"];\n";
    }
    for (TaskId dep : tasks_[id].after) os << "  t" << dep << " -> t" << id << " [style=dashed];\n";
  }
  os << "}\n";
  return os.str();
}

}  // namespace cinesched
