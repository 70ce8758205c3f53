#pragma once
/// @brief Executor: runs one rank's share of a Plan for real.
///
/// Local tasks run on a oneTBB task_arena, ready tasks taken in priority
/// order; collective tasks run on the calling thread (the communication
/// thread) in the plan's order, which is the same on every rank, so MPI
/// collectives always match and cannot deadlock, while workers keep running
/// later local tasks that the plan allows.
///
/// MPI thread level: MPI_THREAD_MULTIPLE. Only the communication thread
/// talks to MPI in normal operation (SERIALIZED would do), but a failing
/// worker calls MPI_Abort while the communication thread may sit inside a
/// collective, which only MULTIPLE permits. Open MPI 4.1 provides it.
///
/// Example:
///   TaskBodies bodies{{"render", [&](TaskContext& ctx) { ... }}};
///   Executor exec(Comm(MPI_COMM_WORLD), {.threads = 2});
///   RunReport report = exec.run(plan, bodies);
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "runtime/comm.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/observer.hpp"
#include "runtime/plan.hpp"
#include "runtime/task_context.hpp"

namespace cinesched {

using TaskBody = std::function<void(TaskContext&)>;
/// Task bodies by Task::kind.
using TaskBodies = std::map<std::string, TaskBody, std::less<>>;

struct ExecutorOptions {
  /// Worker threads per rank; 0 = the node's cores divided among its ranks.
  int threads = 0;
  std::uint64_t memory_budget = kUnlimitedBytes;
  std::vector<Observer*> observers;
};

struct RunReport {
  double seconds = 0;
  std::uint64_t peak_reserved_bytes = 0;
  std::uint64_t peak_live_bytes = 0;  // bytes actually held by data values at most
  int threads = 0;
};

class Executor {
 public:
  Executor(const Comm& comm, ExecutorOptions options);
  ~Executor();

  /// Runs this rank's tasks. A task that throws ends the whole job: the
  /// rank, the task and the message are logged and every rank is aborted.
  /// Throws PlanError / BudgetError before any task starts, on every rank,
  /// if the plan is invalid or cannot fit the budget on any rank.
  RunReport run(const Plan& plan, const TaskBodies& bodies);

  /// The arena the workers run in: build what tasks use (BVHs) inside it.
  tbb::task_arena& arena();
  int threads() const { return threads_; }
  const Comm& comm() const { return comm_; }

 private:
  Comm comm_;
  ExecutorOptions options_;
  int threads_;
  std::unique_ptr<tbb::global_control> parallelism_;
  std::unique_ptr<tbb::task_arena> arena_;
};

/// Default worker count: the cores of this node divided among its ranks.
int default_threads(const Comm& comm);

}  // namespace cinesched
