#include "runtime/simulator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <queue>
#include <stdexcept>
#include <unordered_map>

#include "runtime/scheduler.hpp"

namespace cinesched {
namespace {

// A task occupying a worker or a communication thread of one rank.
struct Running {
  double end;
  std::uint64_t order;  // start order: of equal ends, the earlier start completes first
  int rank;
  int worker;
  TaskId id;
  double start;
  std::uint64_t reserved;     // the rank's reservation when the task started
  std::uint32_t version = 0;  // a task's end moves when its rank's speed changes
};

// A task's progress on one rank under processor sharing.
struct Progress {
  double remaining;  // seconds of work at full speed
  double since;      // when `remaining` was last brought up to date
  std::uint32_t version;
};

struct EndsLater {
  bool operator()(const Running& a, const Running& b) const {
    return a.end != b.end ? a.end > b.end : a.order > b.order;
  }
};

struct RankState {
  RankState(const Plan& plan, int rank, const SimulatedMachine& machine, std::uint64_t peak)
      : scheduler(plan, rank, machine.memory_budget, Scheduler::Validated{peak}) {
    // Ascending is already a min-heap: the lowest free slot is taken first.
    for (int w = 0; w < machine.threads; ++w) free_workers.push_back(w);
  }
  Scheduler scheduler;
  std::vector<int> free_workers;  // min-heap of worker slots
  bool comm_busy = false;         // in a collective, or waiting in it for the other ranks
  bool in_collective = false;     // running one (not waiting): takes a core
  bool waiting = false;           // arrived at one the others have not: polls
  Progress collective{};          // the running collective's, on this rank
  TaskId collective_id = 0;
  double collective_start = 0;
  std::uint64_t collective_reserved = 0;
  std::vector<TaskId> active;  // local tasks running
  bool touched = false;        // listed in Simulation::touched_
  SimulatedRank result;
};

// The event loop: completions in time order; after all completions at one
// instant, the ranks they touched hand out what became ready. Handing out
// only then makes a worker freed at time t take the best task ready at t,
// not the best ready before the other completions at t.
class Simulation {
 public:
  Simulation(const Plan& plan, const CostSource& costs, const SimulatedMachine& machine,
             std::vector<Observer*> observers)
      : plan_(plan),
        costs_(costs),
        observers_(std::move(observers)),
        cores_(machine.cores_per_rank),
        collective_threads_(machine.collective_threads),
        waiting_threads_(machine.waiting_collective_threads) {
    if (!(machine.waiting_collective_threads >= 0) ||
        !std::isfinite(machine.waiting_collective_threads)) {
      throw std::invalid_argument(fmt::format("a waiting collective's threads must be >= 0, got {}",
                                              machine.waiting_collective_threads));
    }
    if (!(machine.cores_per_rank >= 0) || !std::isfinite(machine.cores_per_rank)) {
      throw std::invalid_argument(
          fmt::format("cores per rank must be >= 0, got {}", machine.cores_per_rank));
    }
    if (machine.threads < 1) {
      throw std::invalid_argument(
          fmt::format("a simulated rank needs at least one thread, got {}", machine.threads));
    }
    plan.validate();
    // Validated once and every rank's peak taken in one sweep, rather than
    // once per rank as a Scheduler of the Executor does: each Scheduler then
    // builds from its rank's share only.
    const std::vector<std::uint64_t> peaks = plan.sequential_peaks();
    ranks_.reserve(std::size_t(plan.ranks()));
    for (int r = 0; r < plan.ranks(); ++r) ranks_.emplace_back(plan, r, machine, peaks[r]);
  }

  SimulationResult run() {
    for (int r = 0; r < plan_.ranks(); ++r) {
      notify_reserved(r, 0);
      dispatch(r, 0);
    }
    while (!running_.empty()) {
      const double now = running_.top().end;
      while (!running_.empty() && running_.top().end == now) {
        Running done = running_.top();
        running_.pop();
        // Superseded entries: the rank's speed changed since they were made.
        if (done.worker == kCommThread) {
          const RankState& s = ranks_[done.rank];
          if (!s.in_collective || s.collective.version != done.version) continue;
        } else {
          auto it = progress_.find(done.id);
          if (it == progress_.end() || it->second.version != done.version) continue;
        }
        complete(done);
      }
      for (int r : touched_) {
        ranks_[r].touched = false;
        dispatch(r, now);
      }
      touched_.clear();
    }
    SimulationResult result;
    result.ranks.reserve(ranks_.size());
    for (int r = 0; r < plan_.ranks(); ++r) {
      RankState& s = ranks_[r];
      // Admission in plan order cannot deadlock (see scheduler.hpp): a rank
      // left with work is a bug here, not a property of the plan.
      if (!s.scheduler.all_finished()) {
        throw std::logic_error(fmt::format("simulation stalled on rank {} with tasks left", r));
      }
      s.result.peak_reserved_bytes = s.scheduler.budget().peak();
      result.seconds = std::max(result.seconds, s.result.seconds);
      result.ranks.push_back(std::move(s.result));
    }
    return result;
  }

 private:
  void dispatch(int rank, double now) {
    RankState& s = ranks_[rank];
    while (!s.free_workers.empty()) {
      std::optional<TaskId> id = s.scheduler.pop_local();
      if (!id) break;
      std::pop_heap(s.free_workers.begin(), s.free_workers.end(), std::greater<>());
      const int worker = s.free_workers.back();
      s.free_workers.pop_back();
      start(rank, *id, worker, now);
    }
    if (s.comm_busy) return;
    std::optional<TaskId> collective = s.scheduler.pop_collective();
    if (!collective) return;
    // Every rank reaches collectives in the same plan order and none passes
    // one before all have reached it, so the ranks waiting are waiting at
    // this one, and the last to arrive (now) starts it.
    s.comm_busy = true;
    if (++arrived_ < plan_.ranks()) {
      // It polls until the last rank arrives: the locals beside it slow down.
      const double before = speed(s);
      s.waiting = true;
      reflow(rank, now, before);
      return;
    }
    arrived_ = 0;
    for (int r = 0; r < plan_.ranks(); ++r) start(r, *collective, kCommThread, now);
  }

  void start(int rank, TaskId id, int worker, double now) {
    const double cost = cost_of(id, rank);
    RankState& s = ranks_[rank];
    const std::uint64_t reserved = s.scheduler.budget().reserved();
    const TaskView view{id, plan_.task(id), rank, worker, now, now, reserved};
    for (Observer* o : observers_) o->on_task_start(view);
    const double before = speed(s);
    if (worker == kCommThread) {
      s.waiting = false;
      s.in_collective = true;
      s.collective = {cost, now, s.collective.version + 1};
      s.collective_id = id;
      s.collective_start = now;
      s.collective_reserved = reserved;
      if (speed(s) == before) {
        schedule_collective(rank, id, now);
        return;
      }
    } else {
      s.active.push_back(id);
      progress_[id] = {cost, now, 0};
      starts_[id] = {now, reserved, worker};
      // Only the new task needs an end unless the others' speed changed.
      if (speed(s) == before) {
        schedule(rank, id, now);
        return;
      }
    }
    reflow(rank, now, before);
  }

  // Every task of a rank, its collective too, progresses at cores / busy
  // threads of full speed, at most 1; a collective waiting for its last
  // rank counts too, though it does no work.
  double speed(const RankState& s) const {
    const double busy = double(s.active.size()) + (s.in_collective ? collective_threads_ : 0) +
                        (s.waiting ? waiting_threads_ : 0);
    return cores_ <= 0 || busy <= cores_ ? 1.0 : cores_ / busy;
  }

  // The rank's busy threads changed at `now`: every running task keeps the
  // work it did at the old speed and gets a new end.
  void reflow(int rank, double now, double before) {
    RankState& s = ranks_[rank];
    if (speed(s) == before) return;
    auto advance = [&](Progress& p) {
      p.remaining = std::max(0.0, p.remaining - (now - p.since) * before);
      p.since = now;
      ++p.version;
    };
    for (TaskId id : s.active) {
      advance(progress_[id]);
      schedule(rank, id, now);
    }
    if (s.in_collective) {
      advance(s.collective);
      schedule_collective(rank, s.collective_id, now);
    }
  }

  void schedule_collective(int rank, TaskId id, double now) {
    const RankState& s = ranks_[rank];
    running_.push({now + s.collective.remaining / speed(s), started_++, rank, kCommThread, id,
                   s.collective_start, s.collective_reserved, s.collective.version});
  }

  void schedule(int rank, TaskId id, double now) {
    const Progress& p = progress_[id];
    const Start& st = starts_[id];
    running_.push({now + p.remaining / speed(ranks_[rank]), started_++, rank, st.worker, id,
                   st.start, st.reserved, p.version});
  }

  void complete(const Running& done) {
    RankState& s = ranks_[done.rank];
    const Task& task = plan_.task(done.id);
    // A simulated task runs from its start to its end: it never waits for a core.
    const TaskView view{done.id,    task,     done.rank,     done.worker,
                        done.start, done.end, done.reserved, done.end - done.start};
    for (Observer* o : observers_) o->on_task_end(view);
    auto busy = s.result.busy_seconds.find(task.kind);
    if (busy == s.result.busy_seconds.end())
      busy = s.result.busy_seconds.emplace(task.kind, 0.0).first;
    busy->second += done.end - done.start;
    s.result.seconds = std::max(s.result.seconds, done.end);
    s.scheduler.finish(done.id);
    notify_reserved(done.rank, done.end);
    const double before = speed(s);
    if (done.worker == kCommThread) {
      s.comm_busy = false;
      s.in_collective = false;
    } else {
      s.free_workers.push_back(done.worker);
      std::push_heap(s.free_workers.begin(), s.free_workers.end(), std::greater<>());
      s.active.erase(std::find(s.active.begin(), s.active.end(), done.id));
      progress_.erase(done.id);
      starts_.erase(done.id);
    }
    if (speed(s) != before) reflow(done.rank, done.end, before);
    if (!s.touched) {
      s.touched = true;
      touched_.push_back(done.rank);
    }
  }

  double cost_of(TaskId id, int rank) const {
    const double seconds = costs_.seconds(plan_, id, rank);
    if (!std::isfinite(seconds) || seconds < 0) {
      throw std::invalid_argument(fmt::format(
          "the cost of task '{}' on rank {} is {} seconds; a cost must be finite and >= 0",
          plan_.task(id).name, rank, seconds));
    }
    return seconds;
  }

  void notify_reserved(int rank, double now) {
    if (observers_.empty()) return;
    const std::uint64_t bytes = ranks_[rank].scheduler.budget().reserved();
    for (Observer* o : observers_) o->on_reserved(rank, now, bytes);
  }

  const Plan& plan_;
  const CostSource& costs_;
  std::vector<Observer*> observers_;
  std::vector<RankState> ranks_;
  std::priority_queue<Running, std::vector<Running>, EndsLater> running_;
  std::uint64_t started_ = 0;
  double cores_;
  double collective_threads_;
  double waiting_threads_;
  struct Start {
    double start;
    std::uint64_t reserved;
    int worker;
  };
  std::unordered_map<TaskId, Progress> progress_;  // running local tasks
  std::unordered_map<TaskId, Start> starts_;
  int arrived_ = 0;           // communication threads waiting at the next collective
  std::vector<int> touched_;  // ranks with completions at the current instant
};

}  // namespace

SimulationResult simulate(const Plan& plan, const CostSource& costs,
                          const SimulatedMachine& machine, std::vector<Observer*> observers) {
  return Simulation(plan, costs, machine, std::move(observers)).run();
}

}  // namespace cinesched
