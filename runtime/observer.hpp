#pragma once
/// @brief Observer: read-only callbacks on what an executor does.
///
/// The trace writer and the run summary plug in here; executors call every
/// observer from the thread that ran the task, so implementations lock.
#include <cstdint>

#include <cinesched/runtime/plan.hpp>

namespace cinesched {

/// What an observer may see of one task run.
struct TaskView {
  TaskId id;
  const Task& task;
  int rank;
  int worker;                    // oneTBB worker slot, or kCommThread for collectives
  double start_seconds;          // since the executor started
  double end_seconds;            // == start_seconds in on_task_start
  std::uint64_t reserved_bytes;  // this rank's reservation when the task started
  /// In on_task_end: the CPU time of the thread that ran the body, from its
  /// start to its end (CLOCK_THREAD_CPUTIME_ID). Below end - start when the
  /// thread waited for a core (or slept); a body that runs on one thread
  /// spends the difference not running.
  double cpu_seconds = 0;
};

inline constexpr int kCommThread = -1;

class Observer {
 public:
  virtual ~Observer() = default;
  virtual void on_task_start(const TaskView&) {}
  virtual void on_task_end(const TaskView&) {}
  /// The rank's reserved bytes changed (admission or release) at `seconds`.
  virtual void on_reserved(int /*rank*/, double /*seconds*/, std::uint64_t /*bytes*/) {}
};

}  // namespace cinesched
