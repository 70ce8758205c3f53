// The real executor under mpiexec: collectives in plan order on every rank
// while workers run local tasks, data flowing through the store, the budget.
#include <gtest/gtest.h>
#include <mpi.h>
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include <tbb/global_control.h>

#include "runtime/error.hpp"
#include "runtime/executor.hpp"
#include "runtime/kind_times.hpp"
#include "runtime/trace.hpp"

namespace cinesched {
namespace {

// Each rank produces a value per step locally; a collective sums the values
// of that step over all ranks (MPI_Allreduce) and the next local tasks use
// the sum. Local tasks sleep randomly per rank so ranks reach collectives at
// different times and in different interleavings with their workers.
TEST(Executor, CollectivesMatchAcrossRanksAndDataFlows) {
  Comm comm(MPI_COMM_WORLD);
  const int P = comm.size(), steps = 12;
  Plan plan(P);
  std::vector<std::vector<DataId>> local_value(steps, std::vector<DataId>(P));
  std::vector<std::vector<DataId>> summed(steps, std::vector<DataId>(P));
  for (int s = 0; s < steps; ++s) {
    Task collective{.kind = "sum", .name = "S" + std::to_string(s), .args = {s}};
    for (int r = 0; r < P; ++r) {
      local_value[s][r] = plan.add_data("v" + std::to_string(s) + "@" + std::to_string(r), r, 8);
      Task t{.kind = "produce",
             .name = "L" + std::to_string(s) + "@" + std::to_string(r),
             .rank = r,
             .outputs = {local_value[s][r]},
             .args = {s}};
      if (s > 0) t.inputs.push_back(summed[s - 1][r]);
      plan.add_task(std::move(t));
      summed[s][r] = plan.add_data("s" + std::to_string(s) + "@" + std::to_string(r), r, 8);
      collective.inputs.push_back(local_value[s][r]);
      collective.outputs.push_back(summed[s][r]);
    }
    plan.add_task(std::move(collective));
  }
  std::mt19937 rng(comm.rank() * 77 + 1);
  std::mutex rng_mutex;
  std::vector<long> seen_sums(steps, -1);
  TaskBodies bodies;
  bodies["produce"] = [&](TaskContext& ctx) {
    int s = int(ctx.task().args[0]);
    long prev = s > 0 ? ctx.get<long>(ctx.local_inputs()[0]) : 0;
    int ms;
    {
      std::lock_guard lock(rng_mutex);
      ms = int(rng() % 4);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    ctx.put(ctx.local_outputs()[0], std::make_shared<long>(prev + ctx.rank() + s), sizeof(long));
  };
  bodies["sum"] = [&](TaskContext& ctx) {
    long mine = ctx.get<long>(ctx.local_inputs()[0]);
    long step = ctx.task().args[0];
    long pair[2] = {mine, step}, total[2] = {0, 0}, steps_max[2] = {0, 0};
    MPI_Allreduce(pair, total, 2, MPI_LONG, MPI_SUM, ctx.comm().handle());
    MPI_Allreduce(pair, steps_max, 2, MPI_LONG, MPI_MAX, ctx.comm().handle());
    // Every rank is in the same collective: the step index agrees everywhere.
    if (steps_max[1] != step || total[1] != step * ctx.comm().size()) {
      throw std::runtime_error("collectives out of order");
    }
    seen_sums[step] = total[0];
    ctx.put(ctx.local_outputs()[0], std::make_shared<long>(total[0]), sizeof(long));
  };
  TraceRecorder trace;
  Executor exec(comm, {.threads = 2, .observers = {&trace}});
  RunReport report = exec.run(plan, bodies);
  // Closed form of the recurrence: v_s(r) = sum_{s-1} + r + s, sum_s = sum_r v_s(r).
  long expected = 0;
  for (int s = 0; s < steps; ++s) {
    long next = 0;
    for (int r = 0; r < P; ++r) next += expected + r + s;
    expected = next;
    EXPECT_EQ(seen_sums[s], expected) << "step " << s;
  }
  EXPECT_EQ(trace.records().size(), std::size_t(2 * steps));
  EXPECT_EQ(report.peak_reserved_bytes > 0, true);
}

// Many independent local tasks of random size under a tight budget, four
// workers: the reservation never exceeds the budget (observer samples), and
// every item's value was destroyed when the budget gave its bytes back.
TEST(Executor, NeverExceedsTheBudgetWithConcurrentWorkers) {
  Comm comm(MPI_COMM_WORLD);
  Plan plan(comm.size());
  std::mt19937 rng(99);
  for (int r = 0; r < comm.size(); ++r) {
    for (int k = 0; k < 60; ++k) {
      DataId d = plan.add_data("d", r, 1000 + rng() % 9000);
      plan.add_task({.kind = "make", .name = "M" + std::to_string(k), .rank = r, .outputs = {d}});
      plan.add_task({.kind = "use", .name = "U" + std::to_string(k), .rank = r, .inputs = {d}});
    }
  }
  const std::uint64_t budget = 25000;
  struct Watch : Observer {
    std::atomic<std::uint64_t> worst{0};
    void on_reserved(int, double, std::uint64_t bytes) override {
      std::uint64_t w = worst;
      while (bytes > w && !worst.compare_exchange_weak(w, bytes)) {
      }
    }
  } watch;
  std::atomic<int> alive{0}, max_alive{0};
  struct Counted {
    std::atomic<int>* alive;
    explicit Counted(std::atomic<int>* a) : alive(a) { ++*alive; }
    ~Counted() { --*alive; }
  };
  TaskBodies bodies;
  bodies["make"] = [&](TaskContext& ctx) {
    DataId out = ctx.local_outputs()[0];
    ctx.put(out, std::make_shared<Counted>(&alive), ctx.plan().data()[out].bytes);
    int a = alive, m = max_alive;
    while (a > m && !max_alive.compare_exchange_weak(m, a)) {
    }
  };
  bodies["use"] = [](TaskContext& ctx) { (void)ctx.get<Counted>(ctx.local_inputs()[0]); };
  Executor exec(comm, {.threads = 4, .memory_budget = budget, .observers = {&watch}});
  RunReport report = exec.run(plan, bodies);
  EXPECT_LE(report.peak_reserved_bytes, budget);
  EXPECT_LE(report.peak_live_bytes, report.peak_reserved_bytes);
  EXPECT_GT(report.peak_live_bytes, 0u);
  EXPECT_LE(watch.worst.load(), budget);
  EXPECT_EQ(alive.load(), 0);  // every value destroyed on release
  EXPECT_LE(max_alive.load(), int(budget / 1000));
}

// The Chrome trace gathers every rank's tasks into one file that Perfetto
// reads: complete events with one pid per rank and a reserved-bytes counter.
TEST(Trace, WritesOneChromeTraceWithEveryRank) {
  Comm comm(MPI_COMM_WORLD);
  Plan plan(comm.size());
  for (int r = 0; r < comm.size(); ++r) {
    DataId d = plan.add_data("d", r, 64);
    plan.add_task({.kind = "make", .name = "M" + std::to_string(r), .rank = r, .outputs = {d}});
    plan.add_task({.kind = "all", .name = "A" + std::to_string(r), .inputs = {d}});
  }
  TaskBodies bodies{
      {"make",
       [](TaskContext& ctx) { ctx.put(ctx.local_outputs()[0], std::make_shared<int>(1), 64); }},
      {"all", [](TaskContext& ctx) { ctx.comm().barrier(); }}};
  TraceRecorder trace;
  Executor exec(comm, {.threads = 1, .observers = {&trace}});
  exec.run(plan, bodies);
  const std::string path = std::filesystem::temp_directory_path() /
                           ("cinesched_trace_" + std::to_string(comm.size()) + ".json");
  trace.write_chrome_trace(comm, path);
  if (comm.rank() != 0) return;
  std::ifstream in(path);
  auto j = nlohmann::json::parse(in);
  std::set<int> pids;
  int complete = 0, counters = 0;
  for (const auto& e : j.at("traceEvents")) {
    if (e.at("ph") == "X") {
      ++complete;
      pids.insert(e.at("pid").get<int>());
      EXPECT_GE(e.at("dur").get<double>(), 0.0);
    }
    if (e.at("ph") == "C") ++counters;
  }
  // Each rank ran its own local task and every collective.
  EXPECT_EQ(complete, comm.size() * (1 + comm.size()));
  EXPECT_EQ(int(pids.size()), comm.size());
  EXPECT_GT(counters, 0);
  std::filesystem::remove(path);
}

// A local task that throws on one rank while the others wait to enter a
// collective: every rank gets the same Error (rank, task, message), no body
// that depends on the failure runs, and the executor runs the next plan.
TEST(Executor, ALocalFailureIsTheSameErrorOnEveryRankAndTheExecutorStaysUsable) {
  Comm comm(MPI_COMM_WORLD);
  const int P = comm.size(), victim = P - 1;
  Plan plan(P);
  std::vector<DataId> produced(P);
  for (int r = 0; r < P; ++r) {
    produced[r] = plan.add_data("v@" + std::to_string(r), r, 8);
    plan.add_task({.kind = r == victim ? "boom" : "produce",
                   .name = "L@" + std::to_string(r),
                   .rank = r,
                   .outputs = {produced[r]}});
  }
  plan.add_task({.kind = "sum", .name = "S", .inputs = produced});
  for (int r = 0; r < P; ++r)
    plan.add_task(
        {.kind = "after", .name = "A@" + std::to_string(r), .rank = r, .after = {TaskId(P)}});
  std::atomic<int> collectives{0}, afters{0};
  TaskBodies bodies{
      {"produce",
       [](TaskContext& ctx) { ctx.put(ctx.local_outputs().at(0), std::make_shared<int>(1), 8); }},
      {"boom",
       [](TaskContext&) {
         std::this_thread::sleep_for(std::chrono::milliseconds(50));
         throw std::runtime_error("disk full (deliberate)");
       }},
      {"sum",
       [&](TaskContext& ctx) {
         ++collectives;
         ctx.comm().barrier();
       }},
      {"after", [&](TaskContext&) { ++afters; }}};
  Executor exec(comm, {.threads = 2});
  try {
    exec.run(plan, bodies);
    ADD_FAILURE() << "run returned although a task threw";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), victim);
    EXPECT_EQ(e.task(), "L@" + std::to_string(victim));
    EXPECT_EQ(e.message(), "disk full (deliberate)");
    EXPECT_NE(std::string(e.what()).find("rank " + std::to_string(victim)), std::string::npos);
  }
  EXPECT_EQ(collectives.load(), 0) << "the collective after the failure ran";
  EXPECT_EQ(afters.load(), 0) << "a task after the failure ran";

  // The same executor, a plan that succeeds.
  Plan ok(P);
  ok.add_task({.kind = "sum", .name = "S"});
  EXPECT_NO_THROW(exec.run(ok, bodies));
  EXPECT_EQ(collectives.load(), 1);
}

// A failure after the last collective is still agreed on at the end.
TEST(Executor, AFailureAfterTheLastCollectiveReachesEveryRank) {
  Comm comm(MPI_COMM_WORLD);
  const int P = comm.size();
  Plan plan(P);
  plan.add_task({.kind = "sum", .name = "S"});
  plan.add_task({.kind = "boom", .name = "W@0", .rank = 0, .after = {0}});
  TaskBodies bodies{{"sum", [](TaskContext& ctx) { ctx.comm().barrier(); }},
                    {"boom", [](TaskContext&) { throw std::runtime_error("callback threw"); }}};
  Executor exec(comm, {.threads = 1});
  try {
    exec.run(plan, bodies);
    ADD_FAILURE() << "run returned although a task threw";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), 0);
    EXPECT_EQ(e.task(), "W@0");
    EXPECT_EQ(e.message(), "callback threw");
  }
}

// More workers than oneTBB allows are cut to what it allows (a launch's
// binding decides, not a thread option written for another machine).
TEST(Executor, CutsAThreadCountAboveWhatOneTbbAllows) {
  Comm comm(MPI_COMM_WORLD);
  const int limit = tbb_worker_limit();
  Executor exec(comm, {.threads = limit + 1});
  EXPECT_EQ(exec.threads(), limit);
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  Executor capped(comm, {.threads = 5});
  EXPECT_EQ(capped.threads(), 1);
  EXPECT_THROW(Executor(comm, {.threads = -1}), Error);
}

TEST(Executor, RejectsAPlanThatCannotFitBeforeRunningAnything) {
  Comm comm(MPI_COMM_WORLD);
  Plan plan(comm.size());
  DataId d = plan.add_data("big", 0, 1 << 20);
  plan.add_task({.kind = "make", .name = "Big", .rank = 0, .outputs = {d}});
  std::atomic<int> ran{0};
  TaskBodies bodies{{"make", [&](TaskContext&) { ++ran; }}};
  Executor exec(comm, {.threads = 1, .memory_budget = 1000});
  // Refused everywhere, nobody waits, and every rank says why: the caller's
  // input (BudgetError on rank 0), agreed.
  try {
    exec.run(plan, bodies);
    ADD_FAILURE() << "a plan over its budget ran";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::bad_input) << e.what();
    EXPECT_EQ(e.rank(), 0) << e.what();
    EXPECT_EQ(e.task(), "") << e.what();
    EXPECT_NE(e.message().find("1000"), std::string::npos) << e.what();
    EXPECT_TRUE(std::string(e.what()).starts_with("rank 0: ")) << e.what();
  }
  EXPECT_EQ(ran.load(), 0);
}

// The first core this thread may run on.
int first_allowed_core() {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  pthread_getaffinity_np(pthread_self(), sizeof allowed, &allowed);
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &allowed)) return c;
  }
  return 0;
}

void pin_to(int core) {
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(core, &one);
  pthread_setaffinity_np(pthread_self(), sizeof one, &one);
}

// A composite that shares its core with a busy thread takes about twice its
// wall time, while the time its thread runs stays what its work costs:
// KindTimes reports the two apart (the Session's composite_seconds and
// composite_wait_seconds), so that a composite's figure compares with a
// compositor timed alone. Inequalities only: the machine may be shared.
TEST(Executor, ReportsTheTimeATaskRanApartFromWaitingForACore) {
  Comm comm(MPI_COMM_WORLD);
  Plan plan(comm.size());
  plan.add_task({.kind = "composite", .name = "C(0)"});
  const int core = first_allowed_core();
  std::atomic<bool> spinning{false}, stop{false};
  bool with_neighbour = false;
  TaskBodies bodies{{"composite", [&](TaskContext&) {
                       cpu_set_t before;
                       pthread_getaffinity_np(pthread_self(), sizeof before, &before);
                       pin_to(core);
                       while (with_neighbour && !spinning.load()) std::this_thread::yield();
                       volatile double x = 1;  // fixed work, tens of ms here
                       for (int i = 0; i < 4'000'000; ++i) x = x * 1.0000001 + 1e-9;
                       pthread_setaffinity_np(pthread_self(), sizeof before, &before);
                     }}};
  KindTimes times;
  Executor exec(comm, {.threads = 1, .observers = {&times}});
  struct Split {
    double wall, cpu;
  };
  auto run = [&] {
    times.reset();
    exec.run(plan, bodies);
    return Split{times.seconds_of("composite"), times.cpu_seconds_of("composite")};
  };
  const Split alone = run();

  with_neighbour = true;
  std::thread neighbour([&] {
    pin_to(core);
    spinning = true;
    while (!stop.load(std::memory_order_relaxed)) {
    }
  });
  const Split shared = run();
  stop = true;
  neighbour.join();

  for (const Split& s : {alone, shared}) {
    EXPECT_GT(s.cpu, 0.0);
    EXPECT_LE(s.cpu, s.wall);
  }
  // The neighbour holds the core about half the time: the composite waits
  // about as long as it runs.
  EXPECT_GT(shared.wall - shared.cpu, 0.25 * shared.cpu)
      << "wall " << shared.wall << " s, cpu " << shared.cpu << " s";
  // Its running time is its work's, loaded or not (within 2x: caches, clocks).
  EXPECT_LT(shared.cpu, 2.0 * alone.cpu) << shared.cpu << " s against " << alone.cpu << " s";
  EXPECT_GT(shared.cpu, 0.5 * alone.cpu) << shared.cpu << " s against " << alone.cpu << " s";
}

// A rank that oneTBB allows no worker (a host limit here, a core binding
// under mpiexec) runs every task on the calling thread, collectives still
// in plan order on every rank, and a failure is still one Error everywhere.
TEST(Executor, WithoutWorkersTheCallingThreadRunsEveryTask) {
  Comm comm(MPI_COMM_WORLD);
  const int P = comm.size(), steps = 6;
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  Executor exec(comm, {});
  EXPECT_EQ(exec.threads(), 0);
  Plan plan(P);
  std::vector<DataId> last(P, DataId(-1));
  for (int s = 0; s < steps; ++s) {
    std::vector<DataId> values;
    for (int r = 0; r < P; ++r) {
      values.push_back(plan.add_data("v" + std::to_string(s), r, 8));
      Task t{.kind = "produce",
             .name = "L" + std::to_string(s) + "@" + std::to_string(r),
             .rank = r,
             .outputs = {values.back()},
             .args = {s}};
      plan.add_task(std::move(t));
    }
    plan.add_task({.kind = "sum", .name = "S" + std::to_string(s), .inputs = values, .args = {s}});
  }
  const std::thread::id caller = std::this_thread::get_id();
  std::atomic<int> elsewhere{0}, sums{0};
  TaskBodies bodies{{"produce",
                     [&](TaskContext& ctx) {
                       if (std::this_thread::get_id() != caller) ++elsewhere;
                       ctx.put(ctx.local_outputs().at(0), std::make_shared<long>(1), 8);
                     }},
                    {"sum", [&](TaskContext& ctx) {
                       if (std::this_thread::get_id() != caller) ++elsewhere;
                       long step = ctx.task().args[0], top = -1;
                       MPI_Allreduce(&step, &top, 1, MPI_LONG, MPI_MAX, ctx.comm().handle());
                       if (top != step) throw std::runtime_error("collectives out of order");
                       ++sums;
                     }}};
  EXPECT_NO_THROW(exec.run(plan, bodies));
  EXPECT_EQ(sums.load(), steps);
  EXPECT_EQ(elsewhere.load(), 0);

  TaskBodies failing = bodies;
  failing["produce"] = [&](TaskContext& ctx) {
    if (ctx.rank() == P - 1 && ctx.task().args[0] == 2) throw std::runtime_error("deliberate");
    bodies.at("produce")(ctx);
  };
  try {
    exec.run(plan, failing);
    ADD_FAILURE() << "run returned although a task threw";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), P - 1);
    EXPECT_EQ(e.task(), "L2@" + std::to_string(P - 1));
  }
}

// A local failure racing with the collectives: the victim's task fails at
// a random moment while the others keep entering collectives. Every rank
// must end with the same Error (a rank that skipped a collective its peers
// entered would hang here, caught by ctest's timeout).
TEST(Executor, AFailureRacingTheCollectivesNeverHangs) {
  Comm comm(MPI_COMM_WORLD);
  const int P = comm.size(), steps = 8;
  Plan plan(P);
  for (int s = 0; s < steps; ++s) {
    for (int r = 0; r < P; ++r)
      plan.add_task({.kind = "work",
                     .name = "L" + std::to_string(s) + "@" + std::to_string(r),
                     .rank = r,
                     .args = {s}});
    plan.add_task({.kind = "sum", .name = "S" + std::to_string(s), .args = {s}});
  }
  std::mt19937 rng(comm.rank() + 5);
  Executor exec(comm, {.threads = 2});
  for (int round = 0; round < 40; ++round) {
    const int fail_step = int(rng() % steps);
    const int delay_us = int(rng() % 300);
    TaskBodies bodies{{"work",
                       [&](TaskContext& ctx) {
                         if (ctx.rank() == P - 1 && ctx.task().args[0] == fail_step) {
                           std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
                           throw std::runtime_error("raced");
                         }
                       }},
                      {"sum", [](TaskContext& ctx) {
                         long one = 1, all = 0;
                         MPI_Allreduce(&one, &all, 1, MPI_LONG, MPI_SUM, ctx.comm().handle());
                       }}};
    try {
      exec.run(plan, bodies);
      ADD_FAILURE() << "round " << round << " returned";
    } catch (const Error& e) {
      EXPECT_EQ(e.rank(), P - 1);
      EXPECT_EQ(e.message(), "raced");
    }
  }
}

TEST(Executor, RefusesAnOutputLargerThanItsReservation) {
  Plan plan(1);
  DataId d = plan.add_data("small", 0, 8);
  plan.add_task({.kind = "make", .name = "Liar", .rank = 0, .outputs = {d}});
  DataStore store(1);
  Comm self(MPI_COMM_SELF);
  TaskContext ctx(plan, 0, self, store, 0);
  EXPECT_THROW(ctx.put(d, std::make_shared<int>(1), 9), std::logic_error);
  EXPECT_NO_THROW(ctx.put(d, std::make_shared<int>(1), 8));
}

// A step that fails on one rank fails on every rank with the same Error:
// the first failing rank, the step and its reason, so rank 0 can say why;
// refused input stays bad input, and a nested agreement's Error passes on.
TEST(AllOrNone, EveryRankThrowsTheFirstFailingRanksReason) {
  Comm comm(MPI_COMM_WORLD);
  const int victim = comm.size() - 1;
  try {
    all_or_none(comm, "the step", [&] {
      if (comm.rank() == victim) throw std::runtime_error("disk full on the victim");
    });
    ADD_FAILURE() << "rank " << comm.rank() << " did not throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), victim);
    EXPECT_EQ(e.task(), "the step");
    EXPECT_EQ(e.message(), "disk full on the victim");
    EXPECT_EQ(e.kind(), ErrorKind::failed);
  }
  try {
    all_or_none(comm, "outer", [&] {
      all_or_none(comm, "inner", [&] {
        if (comm.rank() == victim) throw std::invalid_argument("bad value");
      });
    });
    ADD_FAILURE() << "rank " << comm.rank() << " did not throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), victim);
    EXPECT_EQ(e.task(), "inner");
    EXPECT_EQ(e.kind(), ErrorKind::bad_input);
  }
  EXPECT_NO_THROW(all_or_none(comm, "a step that works", [] {}));
}

}  // namespace
}  // namespace cinesched

namespace cinesched {
namespace {

// An MPI error on a communicator of ours is returned, and check_mpi names
// the call, instead of the host's default handler ending the job.
TEST(Comm, ADuplicateReturnsMpiErrorsToCheckMpi) {
  Comm comm(MPI_COMM_WORLD);
  const Comm ours = comm.duplicate();
  int value = 0;
  const int rc = MPI_Send(&value, 1, MPI_INT, comm.size() + 5, 0, ours.handle());  // no such rank
  EXPECT_NE(rc, MPI_SUCCESS);
  try {
    check_mpi(rc, "MPI_Send");
    ADD_FAILURE() << "check_mpi accepted an error code";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(std::string(e.what()).starts_with("MPI_Send failed: ")) << e.what();
  }
}

}  // namespace
}  // namespace cinesched
