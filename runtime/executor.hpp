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
/// it before each collective (a one-integer allreduce on a communicator of
/// the executor's own, which no task's message can match) and at the end,
/// and `run` throws the same cinesched::Error on every rank. Whether a
/// collective runs is decided by that agreement alone, so every rank runs it
/// or none does. The Executor stays usable. A collective body that throws a
/// CollectiveError (runtime/error.hpp: no peer is left inside its messages)
/// fails the run the same way; any other exception from a collective may
/// have left its peers inside it, so the job is aborted (MPI_Abort) after
/// logging rank, task and message.
///
/// Threads: workers come from oneTBB, whose process-wide limit belongs to
/// the host; the Executor never raises it. A rank that oneTBB allows no
/// worker (bound to one core) runs every task on the calling thread, the
/// next collective first whenever it is ready; `threads()` is then 0.
///
/// MPI thread level: any. Every MPI call of a run is made by the thread
/// that calls run(), so MPI_THREAD_FUNNELED (and SINGLE: the workers make no
/// MPI call) need run() on the thread that initialised MPI, SERIALIZED
/// needs the host to make no MPI call meanwhile; MULTIPLE needs nothing.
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
  /// Worker threads per rank; 0 = the node's cores divided among its ranks.
  /// Never more than oneTBB allows this process (a request above it is cut,
  /// with a warning); none: the tasks run on the calling thread.
  int threads = 0;
  std::uint64_t memory_budget = kUnlimitedBytes;
  std::vector<Observer*> observers;
  Logger log;  // null: silent
};

struct RunReport {
  double seconds = 0;
  std::uint64_t peak_reserved_bytes = 0;
  std::uint64_t peak_live_bytes = 0;  // bytes actually held by data values at most
  int threads = 0;                    // workers; 0: every task ran on the calling thread
};

class Executor {
 public:
  Executor(const Comm& comm, ExecutorOptions options);
  ~Executor();

  /// Runs this rank's tasks (collective). Throws cinesched::Error on every
  /// rank if a task failed on any (see above: failed, or out_of_memory for a
  /// failed allocation), and before any task starts if the plan is invalid
  /// (PlanError) or cannot fit the budget (BudgetError) on any rank: then of
  /// kind bad_input, with no task. Called from a thread that MPI's level
  /// does not allow, it throws what check_calling_thread does.
  RunReport run(const Plan& plan, const TaskBodies& bodies);

  /// Throws std::logic_error on this rank alone, before any MPI call, if
  /// the calling thread may not make MPI calls at the host's thread level
  /// (below SERIALIZED, a thread other than the one that initialised MPI):
  /// a precondition, which nothing can agree on from that thread.
  void check_calling_thread() const;

  /// The arena the workers run in: build what tasks use (BVHs) inside it.
  tbb::task_arena& arena();
  /// Worker threads; 0 when every task runs on the calling thread.
  int threads() const { return threads_; }
  /// The MPI thread level the host initialised MPI with.
  int mpi_thread_level() const { return thread_level_; }
  /// The tasks' communicator (a duplicate of the caller's).
  const Comm& comm() const { return comm_; }

 private:
  Comm comm_;
  Comm control_;  // the failure agreements' own
  ExecutorOptions options_;
  int threads_ = 0;
  int thread_level_ = MPI_THREAD_SINGLE;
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
