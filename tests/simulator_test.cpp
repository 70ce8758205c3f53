// The discrete-event simulator on hand-built plans with known answers, and
// the per-rank plan index it and the Scheduler stand on.
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/plan.hpp"
#include "runtime/simulator.hpp"
#include "runtime/trace.hpp"
#include "tests/random_plan.hpp"

namespace cinesched {
namespace {

// Costs by task name; "name@rank" overrides "name" on that rank.
class TableCosts : public CostSource {
 public:
  explicit TableCosts(std::map<std::string, double> table, double otherwise = 1)
      : table_(std::move(table)), otherwise_(otherwise) {}
  double seconds(const Plan& plan, TaskId id, int rank) const override {
    const std::string& name = plan.task(id).name;
    if (auto it = table_.find(name + "@" + std::to_string(rank)); it != table_.end()) {
      return it->second;
    }
    if (auto it = table_.find(name); it != table_.end()) return it->second;
    return otherwise_;
  }

 private:
  std::map<std::string, double> table_;
  double otherwise_;
};

// A cost from the task and rank alone, zero now and then so that several
// tasks end at one instant.
class HashCosts : public CostSource {
 public:
  double seconds(const Plan&, TaskId id, int rank) const override {
    const std::uint32_t h = (id * 2654435761u) ^ (std::uint32_t(rank) * 40503u + 17u);
    return h % 7 == 0 ? 0.0 : 0.5 * double(1 + h % 9);
  }
};

struct TaskRun {
  TaskId id;
  std::string name;
  int rank;
  int worker;
  double start, end;
  std::uint64_t reserved;
};

// Every observer call, in the order made.
class Log : public Observer {
 public:
  void on_task_start(const TaskView& v) override { starts.push_back(of(v)); }
  void on_task_end(const TaskView& v) override { ends.push_back(of(v)); }
  void on_reserved(int rank, double seconds, std::uint64_t bytes) override {
    reserved.push_back({rank, seconds, bytes});
  }
  const TaskRun& end_of(const std::string& name, int rank = 0) const {
    for (const TaskRun& r : ends) {
      if (r.name == name && r.rank == rank) return r;
    }
    throw std::out_of_range("no run of " + name + " on rank " + std::to_string(rank));
  }
  std::vector<std::string> start_order(int rank = 0) const {
    std::vector<std::string> names;
    for (const TaskRun& r : starts) {
      if (r.rank == rank) names.push_back(r.name);
    }
    return names;
  }
  std::vector<TaskRun> starts, ends;
  std::vector<ReservationSample> reserved;

 private:
  static TaskRun of(const TaskView& v) {
    return {v.id, v.task.name, v.rank, v.worker, v.start_seconds, v.end_seconds, v.reserved_bytes};
  }
};

TEST(Simulator, AChainOnOneRankTakesTheSumOfItsCosts) {
  Plan plan(1);
  DataId a = plan.add_data("a", 0, 10), b = plan.add_data("b", 0, 10);
  plan.add_task({.kind = "k", .name = "A", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "B", .rank = 0, .inputs = {a}, .outputs = {b}});
  plan.add_task({.kind = "k", .name = "C", .rank = 0, .inputs = {b}});
  SimulationResult r = simulate(plan, TableCosts({{"A", 1}, {"B", 2}, {"C", 4}}), {.threads = 2});
  EXPECT_DOUBLE_EQ(r.seconds, 7);
  ASSERT_EQ(r.ranks.size(), 1u);
  EXPECT_DOUBLE_EQ(r.ranks[0].seconds, 7);
  EXPECT_DOUBLE_EQ(r.ranks[0].busy_seconds.at("k"), 7);
}

// S, then A and B, then J (after both), all on rank 0.
Plan fan_in_plan() {
  Plan plan(1);
  TaskId s = plan.add_task({.kind = "k", .name = "S", .rank = 0});
  TaskId a = plan.add_task({.kind = "k", .name = "A", .rank = 0, .after = {s}});
  TaskId b = plan.add_task({.kind = "k", .name = "B", .rank = 0, .after = {s}});
  plan.add_task({.kind = "k", .name = "J", .rank = 0, .after = {a, b}});
  return plan;
}

TEST(Simulator, AFanInRunsItsBranchesInParallelOnTwoThreadsThenJoins) {
  const Plan plan = fan_in_plan();
  const TableCosts costs({{"S", 1}, {"A", 2}, {"B", 3}, {"J", 1}});
  Log log;
  EXPECT_DOUBLE_EQ(simulate(plan, costs, {.threads = 2}, {&log}).seconds, 5);
  EXPECT_DOUBLE_EQ(log.end_of("A").start, 1);
  EXPECT_DOUBLE_EQ(log.end_of("B").start, 1);
  EXPECT_NE(log.end_of("A").worker, log.end_of("B").worker);
  EXPECT_DOUBLE_EQ(log.end_of("J").start, 4);
  EXPECT_DOUBLE_EQ(simulate(plan, costs, {.threads = 1}).seconds, 7);
}

// Two threads on one core: A (2 s of work) and B (3 s) start at 1 s and
// share it at half speed until A ends at 5 s; B's last second runs alone, so
// it ends at 6 s and J at 7 s, as on one thread, where two cores give 5 s.
TEST(Simulator, ThreadsSharingACoreRunAtTheirShareOfIt) {
  const Plan plan = fan_in_plan();
  const TableCosts costs({{"S", 1}, {"A", 2}, {"B", 3}, {"J", 1}});
  Log log;
  EXPECT_DOUBLE_EQ(simulate(plan, costs, {.threads = 2, .cores_per_rank = 1}, {&log}).seconds, 7);
  EXPECT_DOUBLE_EQ(log.end_of("A").end, 5);
  EXPECT_DOUBLE_EQ(log.end_of("B").end, 6);
  // Enough cores: no sharing.
  EXPECT_DOUBLE_EQ(simulate(plan, costs, {.threads = 2, .cores_per_rank = 2}).seconds, 5);
  EXPECT_THROW(simulate(plan, costs, {.threads = 2, .cores_per_rank = -1}), std::invalid_argument);
}

// A collective takes a core: on a one-core rank it and a local task beside
// it share the core, each at its share of full speed, as two local tasks do.
TEST(Simulator, ARunningCollectiveSharesTheCoreWithTheLocalTasksBesideIt) {
  Plan plan(1);
  plan.add_task({.kind = "k", .name = "L", .rank = 0});
  plan.add_task({.kind = "c", .name = "C"});
  Log log;
  simulate(plan, TableCosts({{"L", 2}, {"C", 1}}), {.threads = 1, .cores_per_rank = 1}, {&log});
  EXPECT_DOUBLE_EQ(log.end_of("C").end, 2);  // 1 s of work at half speed
  EXPECT_DOUBLE_EQ(log.end_of("L").end, 3);  // 1 s of work done by then, 1 s alone
  // A collective that waits half the time counts as half a thread: both run
  // at 1 / 1.5 of full speed until C's 1 s of work is done at 1.5 s.
  Log shared;
  simulate(plan, TableCosts({{"L", 2}, {"C", 1}}),
           {.threads = 1, .cores_per_rank = 1, .collective_threads = 0.5}, {&shared});
  EXPECT_NEAR(shared.end_of("C").end, 1.5, 1e-12);
  EXPECT_NEAR(shared.end_of("L").end, 2.5, 1e-12);
  // With a core each, neither slows.
  Log apart;
  simulate(plan, TableCosts({{"L", 2}, {"C", 1}}), {.threads = 1, .cores_per_rank = 2}, {&apart});
  EXPECT_DOUBLE_EQ(apart.end_of("C").end, 1);
  EXPECT_DOUBLE_EQ(apart.end_of("L").end, 2);
}

// MPI polls while a rank waits in a collective for the others: on a one-core
// rank the wait takes `waiting_collective_threads` of a thread from the local
// task beside it, and does no work. Rank 0 reaches C at once and waits for
// rank 1's M until 1 s, beside its own L (2 s of work): at a wait of 0.25, L
// runs at 1 / 1.25 then (0.8 s of work), then at half speed beside C's 0.5 s
// (to 2 s, 0.5 s more), and its last 0.7 s alone: it ends at 2.7 s, where a
// wait that takes no core ends it at 2.5 s.
TEST(Simulator, AWaitingCollectivePollsTheCoreOfTheLocalTasksBesideIt) {
  Plan plan(2);
  const DataId m = plan.add_data("m", 1, 8);
  plan.add_task({.kind = "k", .name = "L", .rank = 0});
  plan.add_task({.kind = "k", .name = "M", .rank = 1, .outputs = {m}});
  plan.add_task({.kind = "c", .name = "C", .inputs = {m}});
  const TableCosts costs({{"L", 2}, {"M", 1}, {"C", 0.5}});
  Log polls;
  simulate(plan, costs, {.threads = 1, .cores_per_rank = 1, .waiting_collective_threads = 0.25},
           {&polls});
  EXPECT_NEAR(polls.end_of("L").end, 2.7, 1e-12);
  EXPECT_DOUBLE_EQ(polls.end_of("C", 0).start, 1);  // the wait is not part of the task
  EXPECT_NEAR(polls.end_of("C", 0).end, 2, 1e-12);
  EXPECT_NEAR(polls.end_of("C", 1).end, 1.5, 1e-12);  // rank 1 never waited
  Log idle;
  simulate(plan, costs, {.threads = 1, .cores_per_rank = 1}, {&idle});
  EXPECT_NEAR(idle.end_of("L").end, 2.5, 1e-12);
  // With a core each, the wait slows nothing.
  Log apart;
  simulate(plan, costs, {.threads = 1, .cores_per_rank = 2, .waiting_collective_threads = 0.25},
           {&apart});
  EXPECT_DOUBLE_EQ(apart.end_of("L").end, 2);
  EXPECT_THROW(simulate(plan, costs, {.threads = 1, .waiting_collective_threads = -1}),
               std::invalid_argument);
}

// R0 is quick and R1 slow; the collective starts on both ranks when rank 1
// reaches it, and then takes each rank its own cost.
TEST(Simulator, ACollectiveMakesTheFastRankWaitForTheSlowOne) {
  Plan plan(2);
  DataId s0 = plan.add_data("s0", 0, 8), s1 = plan.add_data("s1", 1, 8);
  DataId c0 = plan.add_data("c0", 0, 8), c1 = plan.add_data("c1", 1, 8);
  plan.add_task({.kind = "render", .name = "R0", .rank = 0, .outputs = {s0}});
  plan.add_task({.kind = "render", .name = "R1", .rank = 1, .outputs = {s1}});
  plan.add_task({.kind = "composite", .name = "C", .inputs = {s0, s1}, .outputs = {c0, c1}});
  plan.add_task({.kind = "write", .name = "W0", .rank = 0, .inputs = {c0}});
  plan.add_task({.kind = "write", .name = "W1", .rank = 1, .inputs = {c1}});
  const TableCosts costs({{"R0", 1}, {"R1", 4}, {"C@0", 2}, {"C@1", 1}, {"W0", 1}, {"W1", 1}});
  Log log;
  SimulationResult r = simulate(plan, costs, {.threads = 1}, {&log});
  EXPECT_DOUBLE_EQ(log.end_of("C", 0).start, 4);
  EXPECT_DOUBLE_EQ(log.end_of("C", 1).start, 4);
  EXPECT_DOUBLE_EQ(log.end_of("C", 0).end, 6);
  EXPECT_DOUBLE_EQ(log.end_of("C", 1).end, 5);
  EXPECT_EQ(log.end_of("C", 0).worker, kCommThread);
  EXPECT_DOUBLE_EQ(r.ranks[0].seconds, 7);
  EXPECT_DOUBLE_EQ(r.ranks[1].seconds, 6);
  EXPECT_DOUBLE_EQ(r.seconds, 7);
  // Waiting for rank 1 is idle time, not time in the composite.
  EXPECT_DOUBLE_EQ(r.ranks[0].busy_seconds.at("composite"), 2);
  EXPECT_DOUBLE_EQ(r.ranks[0].busy_seconds.at("render"), 1);
}

// Two renders of 100 bytes each on two threads overlap unless the budget
// holds one image only: then R2 is admitted once W1 has released R1's.
TEST(Simulator, ABudgetSerialisesTwoRendersThatWouldOtherwiseOverlap) {
  Plan plan(1);
  DataId i1 = plan.add_data("i1", 0, 100), i2 = plan.add_data("i2", 0, 100);
  plan.add_task({.kind = "render", .name = "R1", .rank = 0, .outputs = {i1}});
  plan.add_task({.kind = "write", .name = "W1", .rank = 0, .inputs = {i1}});
  plan.add_task({.kind = "render", .name = "R2", .rank = 0, .outputs = {i2}});
  plan.add_task({.kind = "write", .name = "W2", .rank = 0, .inputs = {i2}});
  const TableCosts costs({{"R1", 2}, {"R2", 2}, {"W1", 1}, {"W2", 1}});

  Log free_log;
  SimulationResult free = simulate(plan, costs, {.threads = 2}, {&free_log});
  EXPECT_DOUBLE_EQ(free.seconds, 3);
  EXPECT_DOUBLE_EQ(free_log.end_of("R2").start, 0);
  EXPECT_EQ(free.ranks[0].peak_reserved_bytes, 200u);

  Log tight_log;
  SimulationResult tight =
      simulate(plan, costs, {.threads = 2, .memory_budget = 100}, {&tight_log});
  EXPECT_DOUBLE_EQ(tight.seconds, 6);
  EXPECT_DOUBLE_EQ(tight_log.end_of("R2").start, 3);
  EXPECT_EQ(tight.ranks[0].peak_reserved_bytes, 100u);
  for (const ReservationSample& s : tight_log.reserved) EXPECT_LE(s.bytes, 100u);
}

// G1 and G2 end at the same instant; what they free is handed out only
// after both: High1 and High2 take the two workers, Low waits.
TEST(Simulator, FreeWorkersTakeTheHighestPriorityFirstAndTiesInPlanOrder) {
  Plan plan(1);
  TaskId g1 = plan.add_task({.kind = "k", .name = "G1", .rank = 0, .priority = 9});
  TaskId g2 = plan.add_task({.kind = "k", .name = "G2", .rank = 0, .priority = 9});
  plan.add_task({.kind = "k", .name = "Low", .rank = 0, .after = {g1}, .priority = 0});
  plan.add_task({.kind = "k", .name = "High1", .rank = 0, .after = {g2}, .priority = 5});
  plan.add_task({.kind = "k", .name = "High2", .rank = 0, .after = {g2}, .priority = 5});
  Log log;
  simulate(plan, TableCosts({}, 1), {.threads = 2}, {&log});
  EXPECT_EQ(log.start_order(), (std::vector<std::string>{"G1", "G2", "High1", "High2", "Low"}));
  EXPECT_DOUBLE_EQ(log.end_of("High1").start, 1);
  EXPECT_DOUBLE_EQ(log.end_of("High2").start, 1);
  EXPECT_DOUBLE_EQ(log.end_of("Low").start, 2);

  Plan ready(1);
  ready.add_task({.kind = "k", .name = "low", .rank = 0, .priority = 1});
  ready.add_task({.kind = "k", .name = "high", .rank = 0, .priority = 5});
  ready.add_task({.kind = "k", .name = "mid", .rank = 0, .priority = 3});
  ready.add_task({.kind = "k", .name = "mid-later", .rank = 0, .priority = 3});
  Log one;
  simulate(ready, TableCosts({}, 1), {.threads = 1}, {&one});
  EXPECT_EQ(one.start_order(), (std::vector<std::string>{"high", "mid", "mid-later", "low"}));
}

// C2 is ready from the start but comes after C1, which waits for a slow
// task on rank 1: C2 may not overtake it on any rank.
TEST(Simulator, CollectivesRunInPlanOrderEvenWhenALaterOneIsReady) {
  Plan plan(2);
  DataId x = plan.add_data("x", 1, 8);
  plan.add_task({.kind = "k", .name = "Slow", .rank = 1, .outputs = {x}});
  plan.add_task({.kind = "c", .name = "C1", .inputs = {x}});
  plan.add_task({.kind = "c", .name = "C2"});
  Log log;
  simulate(plan, TableCosts({{"Slow", 5}}, 1), {.threads = 1}, {&log});
  for (int r : {0, 1}) {
    EXPECT_DOUBLE_EQ(log.end_of("C1", r).start, 5) << r;
    EXPECT_DOUBLE_EQ(log.end_of("C2", r).start, 6) << r;
  }
}

// `after` edges with no data: a collective after a local task of rank 1
// waits for it on rank 0 too, and one after another collective follows it.
TEST(Simulator, CollectivesWaitForWhatTheyRunAfterOnAnyRank) {
  Plan plan(2);
  TaskId slow = plan.add_task({.kind = "k", .name = "Slow", .rank = 1});
  TaskId c1 = plan.add_task({.kind = "c", .name = "C1", .after = {slow}});
  plan.add_task({.kind = "c", .name = "C2", .after = {c1}});
  plan.add_task({.kind = "k", .name = "Next", .rank = 0, .after = {c1}});
  Log log;
  SimulationResult r = simulate(plan, TableCosts({{"Slow", 5}}, 1), {.threads = 1}, {&log});
  EXPECT_DOUBLE_EQ(log.end_of("C1", 0).start, 5);
  EXPECT_DOUBLE_EQ(log.end_of("C2", 0).start, 6);
  EXPECT_DOUBLE_EQ(log.end_of("Next", 0).start, 6);
  EXPECT_DOUBLE_EQ(r.seconds, 7);
}

TEST(Simulator, ObserversSeeEveryTaskOnceOnEachRankWithConsistentTimes) {
  std::mt19937 rng(2024);
  const HashCosts costs;
  for (int trial = 0; trial < 150; ++trial) {
    Plan plan = random_plan(rng);
    const auto peaks = plan.sequential_peaks();
    const std::uint64_t least = *std::max_element(peaks.begin(), peaks.end());
    const std::uint64_t budget = least + rng() % (least + 1);
    const int threads = 1 + int(rng() % 3);
    Log log;
    SimulationResult result =
        simulate(plan, costs, {.threads = threads, .memory_budget = budget}, {&log});
    SCOPED_TRACE("trial " + std::to_string(trial));

    std::map<std::pair<TaskId, int>, TaskRun> started, ended;
    for (const TaskRun& s : log.starts) {
      EXPECT_TRUE(started.emplace(std::pair(s.id, s.rank), s).second) << s.name << " started twice";
      EXPECT_EQ(s.start, s.end);
    }
    for (const TaskRun& e : log.ends) {
      EXPECT_TRUE(ended.emplace(std::pair(e.id, e.rank), e).second) << e.name << " ended twice";
    }
    std::size_t participating = 0;
    for (TaskId id = 0; id < plan.tasks().size(); ++id) {
      for (int r = 0; r < plan.ranks(); ++r) participating += plan.task(id).runs_on(r);
    }
    ASSERT_EQ(started.size(), participating);
    ASSERT_EQ(ended.size(), participating);

    std::vector<double> rank_end(plan.ranks(), 0);
    std::map<std::pair<int, int>, std::vector<std::pair<double, double>>> busy;  // (rank, worker)
    for (const auto& [key, e] : ended) {
      const auto [id, r] = key;
      const Task& t = plan.task(id);
      const TaskRun& s = started.at(key);
      EXPECT_EQ(s.start, e.start);
      EXPECT_EQ(s.worker, e.worker);
      EXPECT_DOUBLE_EQ(e.end, e.start + costs.seconds(plan, id, r)) << t.name;
      EXPECT_LE(e.reserved, budget);
      if (t.collective()) {
        EXPECT_EQ(e.worker, kCommThread);
        EXPECT_EQ(e.start, ended.at({id, 0}).start) << t.name << " starts apart on rank " << r;
      } else {
        EXPECT_GE(e.worker, 0);
        EXPECT_LT(e.worker, threads);
      }
      for (TaskId dep : dependencies_on(plan, id, r)) {
        EXPECT_GE(e.start, ended.at({dep, r}).end) << t.name << " before " << plan.task(dep).name;
      }
      rank_end[r] = std::max(rank_end[r], e.end);
      busy[{r, e.worker}].push_back({e.start, e.end});
    }
    for (auto& [where, spans] : busy) {
      std::sort(spans.begin(), spans.end());
      for (std::size_t i = 1; i < spans.size(); ++i) {
        EXPECT_GE(spans[i].first, spans[i - 1].second)
            << "rank " << where.first << " worker " << where.second << " runs two tasks at once";
      }
    }
    for (int r = 0; r < plan.ranks(); ++r) {
      EXPECT_DOUBLE_EQ(result.ranks[r].seconds, rank_end[r]);
    }
    EXPECT_DOUBLE_EQ(result.seconds, *std::max_element(rank_end.begin(), rank_end.end()));
    for (const ReservationSample& s : log.reserved) EXPECT_LE(s.bytes, budget);
  }
}

// Admitting in plan order holds at least what the plan's own order holds at
// each admission, so under a budget of exactly the sequential peak the
// simulated peak is that peak, and never more than the budget.
TEST(Simulator, PeakReservedNeverExceedsTheBudget) {
  std::mt19937 rng(77);
  const HashCosts costs;
  for (int trial = 0; trial < 150; ++trial) {
    Plan plan = random_plan(rng);
    const auto peaks = plan.sequential_peaks();
    const std::uint64_t budget = *std::max_element(peaks.begin(), peaks.end());
    SimulationResult r = simulate(plan, costs, {.threads = 3, .memory_budget = budget});
    for (int rank = 0; rank < plan.ranks(); ++rank) {
      EXPECT_LE(r.ranks[rank].peak_reserved_bytes, budget) << "trial " << trial;
      EXPECT_GE(r.ranks[rank].peak_reserved_bytes, peaks[rank]) << "trial " << trial;
    }
  }
}

TEST(Simulator, IsDeterministic) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    Plan plan = random_plan(rng);
    TraceRecorder first, second;
    SimulationResult a = simulate(plan, HashCosts(), {.threads = 2}, {&first});
    SimulationResult b = simulate(plan, HashCosts(), {.threads = 2}, {&second});
    EXPECT_EQ(a.seconds, b.seconds);
    ASSERT_EQ(a.ranks.size(), b.ranks.size());
    for (std::size_t r = 0; r < a.ranks.size(); ++r) {
      EXPECT_EQ(a.ranks[r].seconds, b.ranks[r].seconds);
      EXPECT_EQ(a.ranks[r].peak_reserved_bytes, b.ranks[r].peak_reserved_bytes);
      EXPECT_EQ(a.ranks[r].busy_seconds, b.ranks[r].busy_seconds);
    }
    auto ra = first.records(), rb = second.records();
    ASSERT_EQ(ra.size(), rb.size());
    for (std::size_t i = 0; i < ra.size(); ++i) {
      EXPECT_EQ(ra[i].id, rb[i].id);
      EXPECT_EQ(ra[i].rank, rb[i].rank);
      EXPECT_EQ(ra[i].worker, rb[i].worker);
      EXPECT_EQ(ra[i].start_seconds, rb[i].start_seconds);
    }
  }
}

TEST(Simulator, RefusesWhatTheExecutorRefuses) {
  Plan plan(2);
  DataId a = plan.add_data("a", 1, 60), b = plan.add_data("b", 1, 60);
  plan.add_task({.kind = "k", .name = "A", .rank = 1, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "B", .rank = 1, .outputs = {b}});
  plan.add_task({.kind = "k", .name = "C", .rank = 1, .inputs = {a, b}});
  try {
    simulate(plan, TableCosts({}), {.threads = 1, .memory_budget = 100});
    FAIL() << "a plan needing 120 bytes ran under 100";
  } catch (const BudgetError& e) {
    EXPECT_NE(std::string(e.what()).find("rank 1"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(simulate(plan, TableCosts({}), {.threads = 1, .memory_budget = 120}));
  EXPECT_THROW(simulate(plan, TableCosts({}), {.threads = 0}), std::invalid_argument);
  EXPECT_THROW(simulate(plan, TableCosts({{"B", -1}}), {}), std::invalid_argument);
  EXPECT_THROW(simulate(plan, TableCosts({{"B", std::nan("")}}), {}), std::invalid_argument);

  Plan cyclic(1);
  cyclic.add_task({.kind = "k", .name = "X", .rank = 0, .after = {1}});
  cyclic.add_task({.kind = "k", .name = "Y", .rank = 0, .after = {0}});
  EXPECT_THROW(simulate(cyclic, TableCosts({}), {}), PlanError);
}

// One recorder sees all ranks of a simulated run and writes them to one
// file: a pid, a name and a reserved-bytes counter per rank.
TEST(Simulator, TraceRecorderWritesEveryRankWithItsOwnPid) {
  const int ranks = 3;
  Plan plan(ranks);
  Task all{.kind = "all", .name = "All"};
  for (int r = 0; r < ranks; ++r) {
    DataId d = plan.add_data("d" + std::to_string(r), r, 64);
    plan.add_task({.kind = "make", .name = "M" + std::to_string(r), .rank = r, .outputs = {d}});
    all.inputs.push_back(d);
  }
  plan.add_task(std::move(all));
  TraceRecorder trace;
  simulate(plan, TableCosts({{"M1", 3}}), {.threads = 1}, {&trace});
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("cinesched_simulated_trace_" + std::to_string(::getpid()) + ".json"))
                               .string();
  trace.write_chrome_trace(path);
  std::ifstream in(path);
  auto j = nlohmann::json::parse(in);
  std::filesystem::remove(path);
  std::set<int> task_pids, counter_pids, named_pids;
  int complete = 0;
  for (const auto& e : j.at("traceEvents")) {
    if (e.at("ph") == "X") {
      ++complete;
      task_pids.insert(e.at("pid").get<int>());
      if (e.at("name") == "All") {
        EXPECT_DOUBLE_EQ(e.at("ts").get<double>(), 3e6);  // when rank 1's M1 ended
      }
    }
    if (e.at("ph") == "C") counter_pids.insert(e.at("pid").get<int>());
    if (e.at("ph") == "M") named_pids.insert(e.at("pid").get<int>());
  }
  const std::set<int> every{0, 1, 2};
  EXPECT_EQ(complete, 2 * ranks);  // its own task and the collective, per rank
  EXPECT_EQ(task_pids, every);
  EXPECT_EQ(counter_pids, every);
  EXPECT_EQ(named_pids, every);
}

// The plan walked whole for one rank, as sequential_peak was before the
// per-rank index: the reference the indexed version must agree with.
std::uint64_t whole_plan_peak(const Plan& plan, int rank) {
  std::vector<int> consumers(plan.data().size(), 0);
  for (const Task& t : plan.tasks()) {
    for (DataId in : t.inputs) ++consumers[in];
  }
  const auto& data = plan.data();
  std::uint64_t held = 0, peak = 0;
  for (const Task& t : plan.tasks()) {
    if (!t.runs_on(rank)) continue;
    std::uint64_t need = t.scratch_bytes;
    for (DataId out : t.outputs) {
      if (data[out].rank == rank) need += data[out].bytes;
    }
    held += need;
    peak = std::max(peak, held);
    held -= t.scratch_bytes;
    for (DataId in : t.inputs) {
      if (data[in].rank == rank && --consumers[in] == 0) held -= data[in].bytes;
    }
    for (DataId out : t.outputs) {
      if (data[out].rank == rank && consumers[out] == 0) held -= data[out].bytes;
    }
  }
  return peak;
}

TEST(Plan, SequentialPeaksAgreeWithAWalkOfTheWholePlan) {
  std::mt19937 rng(31);
  for (int trial = 0; trial < 200; ++trial) {
    Plan plan = random_plan(rng);
    const auto peaks = plan.sequential_peaks();
    ASSERT_EQ(int(peaks.size()), plan.ranks());
    for (int r = 0; r < plan.ranks(); ++r) {
      EXPECT_EQ(peaks[r], whole_plan_peak(plan, r)) << "trial " << trial << " rank " << r;
      EXPECT_EQ(plan.sequential_peak(r), peaks[r]);
    }
  }
}

TEST(Plan, SharesHoldEachRanksTasksAndWhatCollectivesTouchThere) {
  Plan plan(3);
  DataId a = plan.add_data("a", 2, 1), b = plan.add_data("b", 0, 1);
  TaskId p = plan.add_task({.kind = "k", .name = "P", .rank = 2, .outputs = {a}});
  TaskId c = plan.add_task({.kind = "c", .name = "C", .inputs = {a}, .outputs = {b}, .after = {p}});
  TaskId q = plan.add_task({.kind = "k", .name = "Q", .rank = 0, .inputs = {b}});
  plan.validate();
  EXPECT_EQ(plan.share(2).local_tasks, std::vector<TaskId>{p});
  EXPECT_EQ(plan.share(0).local_tasks, std::vector<TaskId>{q});
  EXPECT_TRUE(plan.share(1).local_tasks.empty());
  EXPECT_EQ(plan.collectives(), std::vector<TaskId>{c});
  EXPECT_EQ(plan.position(c), 0u);
  ASSERT_EQ(plan.share(2).collective_refs.size(), 2u);  // reads a, runs after P
  EXPECT_EQ(plan.share(2).collective_refs[0].kind, CollectiveRef::Kind::input);
  EXPECT_EQ(plan.share(2).collective_refs[1].kind, CollectiveRef::Kind::after);
  ASSERT_EQ(plan.share(0).collective_refs.size(), 1u);  // writes b
  EXPECT_EQ(plan.share(0).collective_refs[0].id, b);
  EXPECT_TRUE(plan.share(1).collective_refs.empty());
  EXPECT_EQ(plan.consumers(a), 1u);
  EXPECT_EQ(plan.item_position(b), 0u);
}

TEST(Plan, RejectsAnOutputAddedAfterItsProducer) {
  Plan plan(1);
  plan.add_task({.kind = "k", .name = "Early", .rank = 0, .outputs = {0}});
  plan.add_data("late", 0, 1);
  try {
    plan.validate();
    FAIL() << "accepted";
  } catch (const PlanError& e) {
    EXPECT_NE(std::string(e.what()).find("'Early'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("added after"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cinesched
