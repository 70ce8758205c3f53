#pragma once
/// @brief Executor: runs one rank's share of a Plan for real.
///
/// Local tasks run on a oneTBB task_arena, ready tasks taken in priority
/// order; collective tasks run on the calling thread (the communication
/// thread) in the plan's order, which is the same on every rank, so MPI
/// collectives always match and cannot deadlock, while workers keep running
/// later local tasks that the plan allows.
///
/// Failures are values: a local task that throws marks the run failed on
/// its rank, which then skips every body still to come; the ranks agree on
/// it before each collective (a one-integer allreduce) and at the end, and
/// `run` throws the same cinesched::Error on every rank. The Executor stays
/// usable. The one exception is a collective body that throws: its peers may
/// be inside the same collective and cannot be reached, so the job is
/// aborted (MPI_Abort) after logging rank, task and message.
///
/// Threads: workers come from oneTBB, whose process-wide limit belongs to
/// the host; the Executor never raises it. A rank bound to one core gets no
/// worker from oneTBB: the constructor then throws, saying so.
///
/// MPI thread level: MPI_THREAD_MULTIPLE (the abort above may happen while
/// the communication thread is inside a collective); the constructor throws
/// if the host initialised MPI with less.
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

#include <tbb/task_arena.h>

#include "runtime/comm.hpp"
#include "runtime/error.hpp"
#include "runtime/log.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/observer.hpp"
#include "runtime/plan.hpp"
#include "runtime/task_context.hpp"

namespace cinesched {

using TaskBody = std::function<void(TaskContext&)>;
/// Task bodies by Task::kind.
using TaskBodies = std::map<std::string, TaskBody, std::less<>>;

struct ExecutorOptions {
  /// Worker threads per rank; 0 = the node's cores divided among its ranks,
  /// within what oneTBB allows this process.
  int threads = 0;
  std::uint64_t memory_budget = kUnlimitedBytes;
  std::vector<Observer*> observers;
  Logger log;  // null: silent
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

  /// Runs this rank's tasks (collective). Throws cinesched::Error on every
  /// rank if a task failed on any (see above); PlanError / BudgetError before
  /// any task starts, on every rank, if the plan is invalid or cannot fit the
  /// budget on any rank.
  RunReport run(const Plan& plan, const TaskBodies& bodies);

  /// The arena the workers run in: build what tasks use (BVHs) inside it.
  tbb::task_arena& arena();
  int threads() const { return threads_; }
  const Comm& comm() const { return comm_; }

 private:
  Comm comm_;
  ExecutorOptions options_;
  int threads_;
  std::unique_ptr<tbb::task_arena> arena_;
};

/// Default worker count: the cores of this node divided among its ranks
/// (collective).
int default_threads(const Comm& comm);

/// Worker threads oneTBB lets an arena of this process have: its
/// max_allowed_parallelism (the affinity mask, or the host's
/// tbb::global_control) less the thread that calls in.
int tbb_worker_limit();

}  // namespace cinesched
