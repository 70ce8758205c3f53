#include "runtime/executor.hpp"

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "runtime/scheduler.hpp"

namespace cinesched {
namespace {

using Clock = std::chrono::steady_clock;

// How many task bodies this thread is inside: a worker that picks up a loop
// job while it waits inside a body (a nested parallel_for) runs one task and
// returns, so the task it waits for is not held up by a long drain.
thread_local int tl_body_depth = 0;

// This thread's CPU time: two calls around a task body tell how long it ran
// on a core, which its wall time does not when threads share the cores.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// One run of one plan on one rank: the scheduler behind a mutex, the data
// store, and the hand-off between workers and the communication thread.
//
// Workers: up to `threads` arena jobs ("loops") are in flight; each loop pops
// the highest-priority ready task under the lock, runs it, finishes it and
// pops again in the same critical section, and exits when nothing is ready.
// A loop is enqueued only for ready tasks that no starting loop will take, so
// a chain runs on one loop without any arena traffic, and priorities hold
// because every pop takes the best ready task at that moment.
//
// Communication thread: runs collectives in plan order. It sleeps only when
// the next collective is not ready; whoever finishes a task then pops that
// collective for it (`handoff_`) and wakes it, so other completions never
// signal it. Every notify happens under the lock and the run returns only
// when every loop has left, so no thread touches a finished Run.
class Run {
 public:
  Run(const Plan& plan, const TaskBodies& bodies, const Comm& comm, const Comm& control,
      const ExecutorOptions& options, tbb::task_arena& arena, int threads)
      : plan_(plan),
        comm_(comm),
        control_(control),
        options_(options),
        observed_(!options.observers.empty()),
        arena_(arena),
        threads_(std::size_t(std::max(0, threads))),
        log_(or_silent(options.log)),
        scheduler_(plan, comm.rank(), options.memory_budget),
        store_(plan.data().size()),
        body_(plan.tasks().size(), nullptr),
        start_(Clock::now()) {
    if (plan.ranks() != comm.size()) {
      throw PlanError("the plan is for " + std::to_string(plan.ranks()) +
                      " ranks but the communicator has " + std::to_string(comm.size()));
    }
    const auto& tasks = plan.tasks();
    const std::string* last_kind = nullptr;  // plans list many tasks of a kind in a row
    const TaskBody* last_body = nullptr;
    for (TaskId id = 0; id < tasks.size(); ++id) {
      const Task& t = tasks[id];
      if (!t.runs_on(comm.rank())) continue;
      if (!last_kind || t.kind != *last_kind) {
        auto it = bodies.find(t.kind);
        if (it == bodies.end()) {
          throw PlanError("task '" + t.name + "' has kind '" + t.kind +
                          "' but no body is bound to it");
        }
        last_kind = &t.kind;
        last_body = &it->second;
      }
      body_[id] = last_body;
    }
  }

  RunReport execute() {
    if (threads_ == 0) {
      arena_.execute([&] { run_on_calling_thread(); });
    } else {
      run_with_workers();
    }
    throw_if_failed_anywhere();
    RunReport report;
    report.seconds = seconds();
    report.peak_reserved_bytes = scheduler_.budget().peak();
    report.peak_live_bytes = store_.peak_live_bytes();
    return report;
  }

 private:
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }

  // No workers (a rank bound to one core): this thread runs every task, the
  // next collective in plan order whenever it is ready (the other ranks may
  // be waiting in it), a ready local task otherwise.
  void run_on_calling_thread() {
    std::unique_lock lock(mutex_);
    notify_reserved();
    while (!scheduler_.all_finished()) {
      std::optional<TaskId> id = scheduler_.pop_collective();
      const bool collective = id.has_value();
      if (!collective) id = scheduler_.pop_local();
      if (!id) {
        // The scheduler admits in plan order, so a task is always ready
        // while any is unfinished; a plan that breaks this is a bug here.
        log_->error("rank {}: no task is ready but {} remain; aborting the job", comm_.rank(),
                    plan_.tasks().size());
        log_->flush();
        std::fprintf(stderr, "cinesched: rank %d: the scheduler has no ready task; aborting\n",
                     comm_.rank());
        comm_.abort(3);
      }
      std::uint64_t reserved = observed_ ? scheduler_.budget().reserved() : 0;
      lock.unlock();
      if (collective) {
        run_collective(*id, reserved);
      } else {
        run_body(*id, tbb::this_task_arena::current_thread_index(), reserved);
      }
      lock.lock();
      complete_locked(*id);
    }
  }

  void run_with_workers() {
    std::unique_lock lock(mutex_);
    notify_reserved();
    spawn_locked();
    // This thread is the communication thread: collectives in plan order.
    while (true) {
      std::optional<TaskId> id;
      if (handoff_) {
        id = handoff_;
        handoff_.reset();
      } else {
        id = scheduler_.pop_collective();
      }
      if (id) {
        std::uint64_t reserved = observed_ ? scheduler_.budget().reserved() : 0;
        lock.unlock();
        run_collective(*id, reserved);
        lock.lock();
        complete_locked(*id);
        spawn_locked();
        continue;
      }
      if (scheduler_.collectives_finished()) break;
      comm_waiting_ = true;
      spin_for_handoff(lock);
      if (!handoff_) cv_.wait(lock);  // woken with a hand-off; spurious wake-ups just loop
      comm_waiting_ = false;
    }
    comm_waiting_ = true;
    cv_.wait(lock, [&] { return scheduler_.all_finished() && loops_ == 0; });
    comm_waiting_ = false;
  }

  // Enqueues loops for the ready tasks that no enqueued, not yet started loop
  // will take, within the thread count. Loops that are running a task are
  // not counted as takers: with threads to spare, a ready task need not wait
  // for a long one to end.
  void spawn_locked() {
    std::size_t ready = scheduler_.ready_locals();
    while (ready > starting_ && loops_ < threads_) {
      ++loops_;
      ++starting_;
      arena_.enqueue([this] { loop(); });
    }
  }

  void loop() {
    const bool nested = tl_body_depth > 0;
    const int worker = tbb::this_task_arena::current_thread_index();
    std::unique_lock lock(mutex_);
    --starting_;
    while (std::optional<TaskId> id = scheduler_.pop_local()) {
      spawn_locked();  // for what this loop leaves ready
      std::uint64_t reserved = observed_ ? scheduler_.budget().reserved() : 0;
      lock.unlock();
      run_body(*id, worker, reserved);
      lock.lock();
      complete_locked(*id);
      if (nested) break;
    }
    --loops_;
    spawn_locked();  // after a nested break tasks may be left ready
    wake_comm_locked();
  }

  // A collective runs on every rank or on none: whether it is skipped is
  // decided by the agreement alone, never by this rank's own failure flag,
  // which a worker may set between the agreement and the body. (A rank that
  // skipped on its own would leave its peers inside the collective, and its
  // next agreement would match their messages.)
  void run_collective(TaskId id, std::uint64_t reserved) {
    if (!agreed_failure_) agree_before_collective();
    if (agreed_failure_) return;
    run_body(id, kCommThread, reserved);
  }

  void run_body(TaskId id, int worker, std::uint64_t reserved) {
    const Task& task = plan_.task(id);
    // After a failure no more local work is computed: the tasks still
    // complete, so that the plan drains and every rank reaches the same
    // collectives.
    if (!task.collective() && failed_.load(std::memory_order_acquire)) return;
    double start = observed_ ? seconds() : 0;
    const double cpu_start = observed_ ? thread_cpu_seconds() : 0;
    TaskView view{id, task, comm_.rank(), worker, start, start, reserved};
    for (Observer* o : options_.observers) o->on_task_start(view);
    ++tl_body_depth;
    try {
      TaskContext ctx(plan_, id, comm_, store_, worker);
      (*body_[id])(ctx);
    } catch (const CollectiveError& e) {
      fail(task, e.what(), ErrorKind::failed, /*peers_left_waiting=*/false);
    } catch (const std::bad_alloc& e) {
      fail(task, error_text(e).c_str(), ErrorKind::out_of_memory, task.collective());
    } catch (const std::exception& e) {
      fail(task, error_text(e).c_str(), ErrorKind::failed, task.collective());
    } catch (...) {
      fail(task, "unknown exception", ErrorKind::failed, task.collective());
    }
    --tl_body_depth;
    if (observed_) {
      view.cpu_seconds = thread_cpu_seconds() - cpu_start;
      view.end_seconds = seconds();
      for (Observer* o : options_.observers) o->on_task_end(view);
    }
  }

  void complete_locked(TaskId id) {
    for (DataId released : scheduler_.finish(id)) store_.erase(released);
    notify_reserved();
    wake_comm_locked();
  }

  // Wakes the communication thread if it waits and now has something to do.
  void wake_comm_locked() {
    if (!comm_waiting_ || handoff_) return;
    if (!scheduler_.collectives_finished()) {
      handoff_ = scheduler_.pop_collective();
      if (handoff_) {
        handed_off_.store(true, std::memory_order_release);
        cv_.notify_one();
      }
    } else if (scheduler_.all_finished() && loops_ == 0) {
      cv_.notify_one();
    }
  }

  // Before sleeping, the communication thread polls for a hand-off for a few
  // microseconds with the lock released: the next collective is often only a
  // few short tasks away, and a futex sleep and wake-up cost more than that.
  // It yields while it polls, so on a full node it gives its core away.
  void spin_for_handoff(std::unique_lock<std::mutex>& lock) {
    constexpr auto kSpin = std::chrono::microseconds(20);
    handed_off_.store(false, std::memory_order_relaxed);
    lock.unlock();
    const auto until = Clock::now() + kSpin;
    while (!handed_off_.load(std::memory_order_acquire) && Clock::now() < until) {
      std::this_thread::yield();
    }
    lock.lock();
  }

  void notify_reserved() {
    if (!observed_) return;
    double now = seconds();
    for (Observer* o : options_.observers)
      o->on_reserved(comm_.rank(), now, scheduler_.budget().reserved());
  }

  // A task failed: remember the first failure and stop computing. The other
  // ranks learn of it at the next collective or at the end. A collective
  // that failed otherwise than by a CollectiveError may have left its peers
  // inside it, where nothing but an abort reaches them.
  // A task's input was checked before the run: what a body throws is a
  // failure, or out of memory.
  void fail(const Task& task, const char* what, ErrorKind kind, bool peers_left_waiting) {
    if (peers_left_waiting) {
      log_->error("rank {}: collective task '{}' ({}) failed: {}; aborting the job", comm_.rank(),
                  task.name, task.kind, what);
      log_->flush();
      std::fprintf(stderr, "cinesched: rank %d: collective task '%s' failed: %s; aborting\n",
                   comm_.rank(), task.name.c_str(), what);
      std::fflush(stderr);
      comm_.abort(3);
    }
    log_->error("rank {}: task '{}' ({}) failed: {}", comm_.rank(), task.name, task.kind, what);
    std::lock_guard guard(failure_mutex_);
    if (failed_.load(std::memory_order_relaxed)) return;
    failed_task_ = task.name;
    failure_message_ = what;
    failure_kind_ = kind;
    failed_.store(true, std::memory_order_release);
  }

  // Before each collective every rank says whether it failed; once one has,
  // every rank skips that collective and all later bodies, at the same point
  // of the plan, so nobody waits inside a collective for a failed peer.
  void agree_before_collective() {
    int mine = failed_.load(std::memory_order_acquire) ? 1 : 0, any = 0;
    check_mpi(MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, control_.handle()), "MPI_Allreduce");
    if (!any) return;
    agreed_failure_ = true;
    failed_.store(true, std::memory_order_release);
  }

  // The lowest failing rank's task and message, thrown on every rank.
  void throw_if_failed_anywhere() {
    const int size = comm_.size();
    bool local = false;
    {
      std::lock_guard guard(failure_mutex_);
      local = !failed_task_.empty();
    }
    int mine = local ? comm_.rank() : size, first = size;
    check_mpi(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, control_.handle()),
              "MPI_Allreduce");
    if (first == size) return;
    int kind = int(failure_kind_);
    check_mpi(MPI_Bcast(&kind, 1, MPI_INT, first, control_.handle()), "MPI_Bcast");
    std::string task = broadcast_string(control_, failed_task_, first);
    std::string message = broadcast_string(control_, failure_message_, first);
    throw Error(AgreedOnEveryRank{}, first, std::move(task), std::move(message), ErrorKind(kind));
  }

  const Plan& plan_;
  const Comm& comm_;     // the tasks' (collective bodies communicate on it)
  const Comm& control_;  // the executor's own agreements, which nothing else can match
  const ExecutorOptions& options_;
  const bool observed_;  // any observers: only then clocks are read
  tbb::task_arena& arena_;
  const std::size_t threads_;
  const Logger log_;
  Scheduler scheduler_;
  DataStore store_;
  std::vector<const TaskBody*> body_;  // per task that runs here
  Clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::size_t loops_ = 0;                // loop jobs enqueued or running (none without workers)
  std::size_t starting_ = 0;             // of which enqueued but not yet started
  bool comm_waiting_ = false;            // the communication thread polls or sleeps on cv_
  std::optional<TaskId> handoff_;        // a collective popped for it while it waited
  std::atomic<bool> handed_off_{false};  // handoff_ was set: polled without the lock
  std::atomic<bool> failed_{false};      // a task failed here, or the ranks agreed one did
  bool agreed_failure_ = false;          // communication thread only
  std::mutex failure_mutex_;
  std::string failed_task_;  // this rank's first failure, if any
  std::string failure_message_;
  ErrorKind failure_kind_ = ErrorKind::failed;
};

}  // namespace

int default_threads(const Comm& comm) {
  int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / std::max(1, comm.ranks_on_node()));
}

int tbb_worker_limit() {
  return int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)) - 1;
}

namespace {

// Why `wanted` workers (0 = the default) cannot be, or "", and the worker
// count otherwise: at most what oneTBB allows, 0 when it allows none (the
// tasks then run on the calling thread). `capped` says the request was cut.
std::string thread_problem(int wanted, int fallback, int& threads, bool& capped) {
  if (wanted < 0)
    return "the thread count must be 0 (the default) or more, not " + std::to_string(wanted);
  const int limit = std::max(0, tbb_worker_limit());
  capped = wanted > limit;
  threads = wanted > 0 ? std::min(wanted, limit) : std::min(fallback, limit);
  return {};
}

const char* thread_level_name(int level) {
  switch (level) {
    case MPI_THREAD_SINGLE:
      return "MPI_THREAD_SINGLE";
    case MPI_THREAD_FUNNELED:
      return "MPI_THREAD_FUNNELED";
    case MPI_THREAD_SERIALIZED:
      return "MPI_THREAD_SERIALIZED";
    default:
      return "MPI_THREAD_MULTIPLE";
  }
}

}  // namespace

Executor::Executor(const Comm& comm, ExecutorOptions options)
    : comm_(comm.duplicate()), control_(comm.duplicate()), options_(std::move(options)) {
  // default_threads is collective: every rank asks, whatever its option.
  const int fallback = default_threads(comm_);
  bool capped = false;
  std::string why = thread_problem(options_.threads, fallback, threads_, capped);
  int mine = why.empty() ? comm_.size() : comm_.rank(), first = comm_.size();
  check_mpi(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, control_.handle()), "MPI_Allreduce");
  if (first != comm_.size()) {
    throw Error(AgreedOnEveryRank{}, first, "", broadcast_string(control_, why, first),
                ErrorKind::bad_input);
  }
  check_mpi(MPI_Query_thread(&thread_level_), "MPI_Query_thread");
  if (capped) {
    // The launch's binding or the host's limit decides, not the option: a
    // job that runs for days should not fail for a thread count.
    or_silent(options_.log)
        ->warn(
            "rank {}: asked for {} worker threads but oneTBB allows {} in this process (its "
            "max_allowed_parallelism less one: the rank's core binding or the host's "
            "tbb::global_control); using {}",
            comm_.rank(), options_.threads, std::max(0, tbb_worker_limit()), threads_);
  }
  if (threads_ > 0) {
    // No slot is reserved for a master thread: the calling thread is busy
    // with collectives, and the workers alone must drain local tasks.
    arena_ = std::make_unique<tbb::task_arena>(threads_, 0);
  } else {
    // One slot, the calling thread's: nested loops inside tasks run there.
    arena_ = std::make_unique<tbb::task_arena>(1, 1);
    or_silent(options_.log)
        ->info(
            "rank {}: oneTBB allows this process no worker thread (the rank is bound to one core, "
            "or the host limited oneTBB): every task and the communication run on the thread "
            "that calls run()",
            comm_.rank());
  }
}

Executor::~Executor() = default;

tbb::task_arena& Executor::arena() { return *arena_; }

void Executor::check_calling_thread() const {
  // Below MPI_THREAD_SERIALIZED only the thread that initialised MPI may
  // call MPI, and every MPI call of a run is made by the thread that calls
  // run(). Nothing can be agreed with the other ranks from the wrong thread.
  if (thread_level_ >= MPI_THREAD_SERIALIZED) return;
  int is_main = 0;
  MPI_Is_thread_main(&is_main);
  if (!is_main) {
    throw std::logic_error(std::string("MPI was initialised with ") +
                           thread_level_name(thread_level_) +
                           ": call from the thread that initialised MPI (or initialise it with "
                           "MPI_THREAD_SERIALIZED or above)");
  }
}

RunReport Executor::run(const Plan& plan, const TaskBodies& bodies) {
  check_calling_thread();
  // Ranks must agree that the plan is runnable before any of them starts:
  // a rank that refused it would otherwise leave the others waiting in its
  // first collective forever. The first refusing rank's reason is every
  // rank's Error, of its kind (a plan or budget that cannot fit is the
  // caller's input, kind_of).
  std::unique_ptr<Run> run;
  int refused = 0, kind = int(ErrorKind::failed);
  std::string why;
  try {
    run = std::make_unique<Run>(plan, bodies, comm_, control_, options_, *arena_, threads_);
  } catch (const std::exception& e) {
    refused = 1;
    kind = int(kind_of(e));
    why = error_text(e);
  }
  int mine = refused ? comm_.rank() : comm_.size(), first = comm_.size();
  check_mpi(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, control_.handle()), "MPI_Allreduce");
  if (first != comm_.size()) {
    check_mpi(MPI_Bcast(&kind, 1, MPI_INT, first, control_.handle()), "MPI_Bcast");
    throw Error(AgreedOnEveryRank{}, first, "", broadcast_string(control_, why, first),
                ErrorKind(kind));
  }
  RunReport report = run->execute();
  report.threads = threads_;
  return report;
}

}  // namespace cinesched
