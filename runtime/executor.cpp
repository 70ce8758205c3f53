#include "runtime/executor.hpp"

#include <spdlog/spdlog.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

#include "runtime/scheduler.hpp"

namespace cinesched {
namespace {

using Clock = std::chrono::steady_clock;

// One run of one plan on one rank: the scheduler behind a mutex, the data
// store, and the hand-off between workers and the communication thread.
class Run {
 public:
  Run(const Plan& plan, const TaskBodies& bodies, const Comm& comm, const ExecutorOptions& options,
      tbb::task_arena& arena)
      : plan_(plan),
        bodies_(bodies),
        comm_(comm),
        options_(options),
        arena_(arena),
        scheduler_(plan, comm.rank(), options.memory_budget),
        store_(plan.data().size()),
        start_(Clock::now()) {
    for (const Task& t : plan.tasks()) {
      if (t.runs_on(comm.rank()) && bodies.find(t.kind) == bodies.end()) {
        throw PlanError("task '" + t.name + "' has kind '" + t.kind + "' but no body is bound to it");
      }
    }
  }

  RunReport execute() {
    {
      std::unique_lock lock(mutex_);
      notify_reserved();
      spawn_ready_locked();
    }
    // This thread is the communication thread: collectives in plan order.
    while (true) {
      TaskId id;
      {
        std::unique_lock lock(mutex_);
        std::optional<TaskId> next;
        cv_.wait(lock, [&] {
          next = scheduler_.pop_collective();
          return next.has_value() || scheduler_.collectives_finished();
        });
        if (!next) break;
        id = *next;
      }
      run_task(id, kCommThread);
    }
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return scheduler_.all_finished(); });
    RunReport report;
    report.seconds = seconds();
    report.peak_reserved_bytes = scheduler_.budget().peak();
    return report;
  }

 private:
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  // One arena job per ready task; each job takes whichever ready task has the
  // highest priority when it starts, so priorities hold even though jobs
  // start in any order.
  void spawn_ready_locked() {
    for (; jobs_ < scheduler_.ready_locals(); ++jobs_) {
      arena_.enqueue([this] { run_next_local(); });
    }
  }

  void run_next_local() {
    TaskId id;
    {
      std::unique_lock lock(mutex_);
      id = *scheduler_.pop_local();
      --jobs_;
    }
    run_task(id, tbb::this_task_arena::current_thread_index());
  }

  void run_task(TaskId id, int worker) {
    const Task& task = plan_.task(id);
    double start = seconds();
    std::uint64_t reserved;
    {
      std::unique_lock lock(mutex_);
      reserved = scheduler_.budget().reserved();
    }
    TaskView view{id, task, comm_.rank(), worker, start, start, reserved};
    for (Observer* o : options_.observers) o->on_task_start(view);
    try {
      TaskContext ctx(plan_, id, comm_, store_, worker);
      bodies_.find(task.kind)->second(ctx);
    } catch (const std::exception& e) {
      fail(task, e.what());
    } catch (...) {
      fail(task, "unknown exception");
    }
    view.end_seconds = seconds();
    for (Observer* o : options_.observers) o->on_task_end(view);
    {
      std::unique_lock lock(mutex_);
      for (DataId released : scheduler_.finish(id)) store_.erase(released);
      notify_reserved();
      spawn_ready_locked();
    }
    cv_.notify_all();
  }

  void notify_reserved() {
    double now = seconds();
    for (Observer* o : options_.observers) o->on_reserved(comm_.rank(), now, scheduler_.budget().reserved());
  }

  // A failure anywhere ends the job everywhere: peers may be waiting for
  // this rank inside a collective, and only an abort frees them promptly.
  [[noreturn]] void fail(const Task& task, const char* what) {
    spdlog::error("rank {}: task '{}' ({}) failed: {}", comm_.rank(), task.name, task.kind, what);
    spdlog::default_logger()->flush();
    std::fflush(stderr);
    comm_.abort(3);
  }

  const Plan& plan_;
  const TaskBodies& bodies_;
  const Comm& comm_;
  const ExecutorOptions& options_;
  tbb::task_arena& arena_;
  Scheduler scheduler_;
  DataStore store_;
  Clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::size_t jobs_ = 0;  // arena jobs enqueued that have not popped a task yet
};

}  // namespace

int default_threads(const Comm& comm) {
  int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / std::max(1, comm.ranks_on_node()));
}

Executor::Executor(const Comm& comm, ExecutorOptions options)
    : comm_(comm.duplicate()),
      options_(std::move(options)),
      threads_(options_.threads > 0 ? options_.threads : default_threads(comm)),
      // mpiexec binds each rank to a core, and oneTBB then caps its workers
      // at zero; the user's --threads is the authority here.
      parallelism_(std::make_unique<tbb::global_control>(
          tbb::global_control::max_allowed_parallelism,
          std::max<std::size_t>(threads_ + 1, tbb::global_control::active_value(
                                                  tbb::global_control::max_allowed_parallelism)))),
      // No slot is reserved for a master thread: the calling thread is busy
      // with collectives, and the workers alone must drain local tasks.
      arena_(std::make_unique<tbb::task_arena>(threads_, 0)) {}

Executor::~Executor() = default;

tbb::task_arena& Executor::arena() { return *arena_; }

RunReport Executor::run(const Plan& plan, const TaskBodies& bodies) {
  // Ranks must agree that the plan is runnable before any of them starts:
  // a rank that refused it would otherwise leave the others waiting in its
  // first collective forever.
  std::unique_ptr<Run> run;
  int refused = 0;
  std::exception_ptr why;
  try {
    run = std::make_unique<Run>(plan, bodies, comm_, options_, *arena_);
  } catch (const std::exception&) {
    refused = 1;
    why = std::current_exception();
  }
  int any_refused = 0;
  check_mpi(MPI_Allreduce(&refused, &any_refused, 1, MPI_INT, MPI_MAX, comm_.handle()),
            "MPI_Allreduce");
  if (why) std::rethrow_exception(why);
  if (any_refused) throw PlanError("the plan was refused on another rank (see its message)");
  RunReport report = run->execute();
  report.threads = threads_;
  return report;
}

}  // namespace cinesched
