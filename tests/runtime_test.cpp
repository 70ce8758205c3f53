// Runtime without MPI: plan validation, the scheduler's order and its budget.
#include <gtest/gtest.h>

#include <random>

#include "runtime/memory_budget.hpp"
#include "runtime/plan.hpp"
#include "runtime/scheduler.hpp"
#include "tests/random_plan.hpp"

namespace cinesched {
namespace {

std::string validation_error(const Plan& plan) {
  try {
    plan.validate();
  } catch (const PlanError& e) {
    return e.what();
  }
  return {};
}

TEST(Plan, AcceptsAWellFormedPlan) {
  Plan plan(2);
  DataId a = plan.add_data("a", 0, 10);
  DataId b = plan.add_data("b", 1, 10);
  DataId c = plan.add_data("c", 0, 10);
  TaskId p0 = plan.add_task({.kind = "k", .name = "P0", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "P1", .rank = 1, .outputs = {b}});
  plan.add_task({.kind = "k", .name = "C", .inputs = {a, b}, .outputs = {c}});
  plan.add_task({.kind = "k", .name = "W", .rank = 0, .inputs = {c}, .after = {p0}});
  EXPECT_EQ(validation_error(plan), "");
}

TEST(Plan, NamesTheTaskWhoseInputIsNeverProduced) {
  Plan plan(1);
  DataId a = plan.add_data("orphan", 0, 1);
  plan.add_task({.kind = "k", .name = "Reader", .rank = 0, .inputs = {a}});
  EXPECT_NE(validation_error(plan).find("'Reader'"), std::string::npos);
  EXPECT_NE(validation_error(plan).find("never produced"), std::string::npos);
}

TEST(Plan, ReportsACycleWithItsTasks) {
  Plan plan(1);
  plan.add_task({.kind = "k", .name = "A", .rank = 0, .after = {1}});
  plan.add_task({.kind = "k", .name = "B", .rank = 0, .after = {0}});
  std::string why = validation_error(plan);
  EXPECT_NE(why.find("cycle"), std::string::npos) << why;
  EXPECT_NE(why.find("'A'"), std::string::npos) << why;
  EXPECT_NE(why.find("'B'"), std::string::npos) << why;
}

TEST(Plan, RejectsAForwardDependency) {
  Plan plan(1);
  plan.add_task({.kind = "k", .name = "First", .rank = 0, .after = {1}});
  plan.add_task({.kind = "k", .name = "Second", .rank = 0});
  EXPECT_NE(validation_error(plan).find("comes later"), std::string::npos);
}

TEST(Plan, RejectsALocalEdgeAcrossRanks) {
  Plan plan(2);
  plan.add_task({.kind = "k", .name = "OnZero", .rank = 0});
  plan.add_task({.kind = "k", .name = "OnOne", .rank = 1, .after = {0}});
  EXPECT_NE(validation_error(plan).find("only through collectives"), std::string::npos);
}

TEST(Plan, RejectsReadingAnItemOfAnotherRank) {
  Plan plan(2);
  DataId a = plan.add_data("a", 0, 1);
  plan.add_task({.kind = "k", .name = "P", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "Q", .rank = 1, .inputs = {a}});
  EXPECT_NE(validation_error(plan).find("'Q'"), std::string::npos);
}

TEST(Plan, RejectsTwoProducers) {
  Plan plan(1);
  DataId a = plan.add_data("a", 0, 1);
  plan.add_task({.kind = "k", .name = "P", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "Again", .rank = 0, .outputs = {a}});
  EXPECT_NE(validation_error(plan).find("'Again'"), std::string::npos);
}

TEST(Plan, RejectsARankOutOfRange) {
  Plan plan(2);
  plan.add_task({.kind = "k", .name = "Far", .rank = 5});
  EXPECT_NE(validation_error(plan).find("'Far'"), std::string::npos);
}

TEST(Plan, SequentialPeakCountsLiveItemsAndScratch) {
  Plan plan(1);
  DataId a = plan.add_data("a", 0, 100);
  DataId b = plan.add_data("b", 0, 50);
  plan.add_task({.kind = "k", .name = "A", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "B", .rank = 0, .outputs = {b}, .scratch_bytes = 7});
  plan.add_task({.kind = "k", .name = "C", .rank = 0, .inputs = {a, b}});
  EXPECT_EQ(plan.sequential_peak(0), 157u);
}

TEST(MemoryBudget, RefusesRatherThanOverdraws) {
  MemoryBudget budget(100);
  EXPECT_TRUE(budget.try_reserve(60));
  EXPECT_FALSE(budget.try_reserve(41));
  EXPECT_EQ(budget.reserved(), 60u);
  EXPECT_TRUE(budget.try_reserve(40));
  budget.release(100);
  EXPECT_EQ(budget.reserved(), 0u);
  EXPECT_EQ(budget.peak(), 100u);
  EXPECT_THROW(budget.release(1), std::logic_error);
}

TEST(MemoryBudget, ParsesUnits) {
  EXPECT_EQ(parse_bytes("1024"), 1024u);
  EXPECT_EQ(parse_bytes("256MiB"), 256u << 20);
  EXPECT_EQ(parse_bytes("1.5GiB"), 3u << 29);
  EXPECT_EQ(parse_bytes("64MB"), 64000000u);
  EXPECT_EQ(parse_bytes("unlimited"), kUnlimitedBytes);
  EXPECT_THROW(parse_bytes("12parsecs"), std::invalid_argument);
  EXPECT_THROW(parse_bytes("lots"), std::invalid_argument);
}

// What was wrong, not a range that hides it ("at most 16 EiB" of -5 MiB).
TEST(MemoryBudget, SaysWhatIsWrongWithABadByteCount) {
  auto why = [](const char* text) {
    try {
      parse_bytes(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(why("-5MiB").find("'-5MiB' is negative"), std::string::npos) << why("-5MiB");
  EXPECT_NE(why("-1").find("is negative"), std::string::npos);
  EXPECT_NE(why("nan").find("'nan' is not a byte count"), std::string::npos) << why("nan");
  EXPECT_NE(why("inf").find("out of range: at most 16 EiB"), std::string::npos);
  EXPECT_NE(why("20EiB").find("unknown unit"), std::string::npos);
  EXPECT_EQ(parse_bytes("0"), 0u);
}

TEST(Scheduler, TakesReadyTasksInPriorityOrder) {
  Plan plan(1);
  plan.add_task({.kind = "k", .name = "low", .rank = 0, .priority = 1});
  plan.add_task({.kind = "k", .name = "high", .rank = 0, .priority = 5});
  plan.add_task({.kind = "k", .name = "mid", .rank = 0, .priority = 3});
  plan.add_task({.kind = "k", .name = "mid-later", .rank = 0, .priority = 3});
  Scheduler s(plan, 0, kUnlimitedBytes);
  std::vector<std::string> order;
  while (auto id = s.pop_local()) order.push_back(plan.task(*id).name);
  EXPECT_EQ(order, (std::vector<std::string>{"high", "mid", "mid-later", "low"}));
}

TEST(Scheduler, RejectsATaskLargerThanTheBudgetWithBothNumbers) {
  Plan plan(1);
  DataId a = plan.add_data("big", 0, 5000);
  plan.add_task({.kind = "k", .name = "Huge", .rank = 0, .outputs = {a}});
  try {
    Scheduler s(plan, 0, 4000);
    FAIL() << "accepted";
  } catch (const BudgetError& e) {
    std::string why = e.what();
    EXPECT_NE(why.find("5000"), std::string::npos) << why;
    EXPECT_NE(why.find("4000"), std::string::npos) << why;
    EXPECT_NE(why.find("'Huge'"), std::string::npos) << why;
  }
}

TEST(Scheduler, CollectivesComeOutInPlanOrderOnly) {
  Plan plan(2);
  DataId a = plan.add_data("a", 0, 1);
  plan.add_task({.kind = "k", .name = "L", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "C1", .inputs = {a}});
  plan.add_task({.kind = "k", .name = "C2"});
  Scheduler s(plan, 0, kUnlimitedBytes);
  EXPECT_FALSE(s.pop_collective());  // C1 waits for L; C2 may not overtake it
  TaskId l = *s.pop_local();
  s.finish(l);
  EXPECT_EQ(plan.task(*s.pop_collective()).name, "C1");
}

// Random plans of local chains, fans, collectives and `after` edges, run with
// a random completion order under random budgets: a task is handed out only
// once its dependencies finished, reservations never exceed the budget, and
// the run always completes (no admission deadlock).
TEST(Scheduler, HonoursDependenciesNeverExceedsTheBudgetAndNeverDeadlocks) {
  std::mt19937 rng(1234);
  for (int trial = 0; trial < 200; ++trial) {
    const Plan plan = random_plan(rng);
    for (int r = 0; r < plan.ranks(); ++r) {
      const std::uint64_t least = plan.sequential_peak(r);
      const std::uint64_t budget = least + rng() % (least + 1);
      Scheduler s(plan, r, budget);
      std::vector<TaskId> running;
      std::vector<char> finished(plan.tasks().size(), 0);
      auto handed_out = [&](TaskId id) {
        for (TaskId dep : dependencies_on(plan, id, r)) {
          ASSERT_TRUE(finished[dep]) << plan.task(id).name << " before " << plan.task(dep).name
                                     << " finished, trial " << trial << ", rank " << r;
        }
        running.push_back(id);
      };
      while (!s.all_finished()) {
        while (auto id = s.pop_local()) handed_out(*id);
        while (auto id = s.pop_collective()) handed_out(*id);
        ASSERT_LE(s.budget().reserved(), budget);
        ASSERT_FALSE(running.empty()) << "deadlock in trial " << trial << " on rank " << r;
        std::size_t pick = rng() % running.size();
        s.finish(running[pick]);
        finished[running[pick]] = 1;
        running.erase(running.begin() + std::ptrdiff_t(pick));
      }
      EXPECT_LE(s.budget().peak(), budget);
      EXPECT_EQ(s.budget().reserved(), 0u);
    }
  }
}

TEST(Scheduler, RefusesAPlanWhoseOwnOrderDoesNotFit) {
  Plan plan(1);
  DataId a = plan.add_data("a", 0, 60);
  DataId b = plan.add_data("b", 0, 60);
  plan.add_task({.kind = "k", .name = "A", .rank = 0, .outputs = {a}});
  plan.add_task({.kind = "k", .name = "B", .rank = 0, .outputs = {b}});
  plan.add_task({.kind = "k", .name = "C", .rank = 0, .inputs = {a, b}});
  EXPECT_THROW(Scheduler(plan, 0, 100), BudgetError);
  EXPECT_NO_THROW(Scheduler(plan, 0, 120));
}

}  // namespace
}  // namespace cinesched
