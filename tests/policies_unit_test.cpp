// Policies are pure: their plans, batch sizes and predictions checked
// without MPI.
#include <gtest/gtest.h>

#include "policies/cost_model.hpp"
#include "policies/policy.hpp"
#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

Job job_of(int images) {
  Job job;
  job.images = images;
  job.width = 32;
  job.height = 16;
  return job;
}

int count_kind(const Plan& plan, const char* kind) {
  int n = 0;
  for (const Task& t : plan.tasks()) n += t.kind == kind;
  return n;
}

TEST(Policies, EveryPlanValidatesForEveryRankCount) {
  for (const Policy& policy : policies()) {
    for (int ranks : {1, 2, 3, 4, 5, 8}) {
      for (int images : {1, 3, 7, 20}) {
        PolicyPlan p = policy.make_plan(job_of(images), ranks);
        EXPECT_NO_THROW(p.plan.validate()) << policy.name << " P=" << ranks << " n=" << images;
        EXPECT_EQ(count_kind(p.plan, kinds::render), ranks * images) << policy.name;
      }
    }
  }
}

TEST(Policies, TraditionalRendersImageIPlusOneOnlyAfterCompositingImageI) {
  PolicyPlan p = find_policy("traditional").make_plan(job_of(4), 3);
  const Plan& plan = p.plan;
  for (TaskId id = 0; id < plan.tasks().size(); ++id) {
    const Task& t = plan.task(id);
    if (t.kind != kinds::render || t.args[0] == 0) continue;
    ASSERT_EQ(t.after.size(), 1u) << t.name;
    const Task& barrier = plan.task(t.after[0]);
    EXPECT_EQ(barrier.kind, kinds::composite);
    EXPECT_EQ(barrier.args[0], t.args[0] - 1) << t.name;
  }
  EXPECT_EQ(count_kind(plan, kinds::composite), 4);
}

TEST(Policies, UnbudgetedPaperPoliciesUseOneBatch) {
  for (const char* name : {"render-then-composite", "multi-composite", "no-gather"}) {
    PolicyPlan p = find_policy(name).make_plan(job_of(10), 4);
    EXPECT_EQ(p.batch_size, 10) << name;
    for (const Task& t : p.plan.tasks()) {
      if (t.kind == kinds::render) {
        EXPECT_TRUE(t.after.empty()) << name << " " << t.name;
      }
    }
  }
  EXPECT_EQ(count_kind(find_policy("multi-composite").make_plan(job_of(10), 4).plan, kinds::gather),
            1);
  EXPECT_EQ(count_kind(find_policy("no-gather").make_plan(job_of(10), 4).plan, kinds::gather), 0);
}

TEST(Policies, NoGatherWritesEachImageOnItsOwner) {
  PolicyPlan p = find_policy("no-gather").make_plan(job_of(7), 3);
  for (const Task& t : p.plan.tasks()) {
    if (t.kind != kinds::write) continue;
    for (auto image : t.args) EXPECT_EQ(image % 3, t.rank) << t.name;
  }
}

TEST(Policies, BatchShrinksWithTheBudgetAndThePlanFits) {
  Job job = job_of(20);
  int previous = 21;
  for (std::uint64_t worth : {200u, 40u, 16u, 8u}) {
    job.budget_bytes = worth * job.image_bytes();
    PolicyPlan p = find_policy("no-gather").make_plan(job, 4);
    EXPECT_LE(p.batch_size, previous);
    previous = p.batch_size;
    for (int r = 0; r < 4; ++r) EXPECT_LE(p.plan.sequential_peak(r), job.budget_bytes);
  }
  EXPECT_LT(previous, 20);
}

TEST(Policies, PipelinedHasNoBarrierBetweenBatches) {
  PolicyPlan p = find_policy("pipelined").make_plan(job_of(16), 2);
  EXPECT_EQ(p.batch_size, 4);
  for (const Task& t : p.plan.tasks()) {
    if (t.kind == kinds::render) {
      EXPECT_TRUE(t.after.empty());
    }
  }
  EXPECT_EQ(count_kind(p.plan, kinds::multi_composite), 4);
}

TEST(CostModel, FollowsTheEquations) {
  CostTable c;
  c.ranks = 2;
  c.images = 2;
  c.render = {1.0, 0.0,   // rank 0: image 0 costs 1, image 1 costs 0
              0.0, 1.0};  // rank 1: the other way round
  c.composite_per_image = 0.1;
  c.multi_composite_per_image = 0.05;
  c.gather_per_image = 0.02;
  EXPECT_DOUBLE_EQ(predict_seconds("traditional", c, 1), 2.2);            // (1+0.1) * 2
  EXPECT_DOUBLE_EQ(predict_seconds("render-then-composite", c, 2), 1.2);  // 1 + 0.2
  EXPECT_DOUBLE_EQ(predict_seconds("multi-composite", c, 2), 1.14);
  EXPECT_DOUBLE_EQ(predict_seconds("no-gather", c, 2), 1.1);
  EXPECT_DOUBLE_EQ(predict_seconds("render-then-composite", c, 1), 2.2);  // batches of 1 = A1
  EXPECT_THROW(predict_seconds("nope", c, 1), std::invalid_argument);
}

TEST(Adaptive, ChoosesTheLeastPredictedAndSaysWhy) {
  Job job = job_of(8);
  PolicyPlan p = find_policy("adaptive").make_plan(job, 4);
  ASSERT_TRUE(p.details.contains("chosen_policy"));
  std::string chosen = p.details["chosen_policy"];
  double best = p.details["predictions"][chosen]["predicted_seconds"];
  for (auto& [name, pred] : p.details["predictions"].items()) {
    EXPECT_LE(best, pred["predicted_seconds"].get<double>()) << name;
  }
  EXPECT_NE(p.details["why"].get<std::string>().find(chosen), std::string::npos);
}

TEST(Adaptive, UsesMeasuredCostsWhenTheyFit) {
  Job job = job_of(2);
  CostTable m;
  m.ranks = 2;
  m.images = 2;
  // A perfectly balanced render and a huge multi-composite: equation 2 wins.
  m.render = {1.0, 1.0, 1.0, 1.0};
  m.composite_per_image = 0.01;
  m.multi_composite_per_image = 10.0;
  m.gather_per_image = 10.0;
  m.measured = true;
  job.measured_costs = m;
  PolicyPlan p = find_policy("adaptive").make_plan(job, 2);
  EXPECT_EQ(p.details["costs"], "measured");
  EXPECT_TRUE(p.details["chosen_policy"] == "render-then-composite" ||
              p.details["chosen_policy"] == "traditional");
}

// A run.json of `policy` on 2 ranks and 2 images, as run_job writes it.
nlohmann::ordered_json run_of(const char* policy, double composite, double gather, double render) {
  nlohmann::ordered_json run = {{"policy", policy},
                                {"ranks", 2},
                                {"images", 2},
                                {"composite_seconds", composite},
                                {"gather_seconds", gather}};
  run["per_rank"] = {{{"rank", 0}, {"render_costs", {render, render}}},
                     {{"rank", 1}, {"render_costs", {render, 2 * render}}}};
  return run;
}

TEST(CostTable, FromRunsTakesEachCompositeFigureFromTheRunThatMeasuredIt) {
  CostTable t = CostTable::from_runs({run_of("traditional", 0.4, 0, 1.0),
                                      run_of("multi-composite", 0.2, 0.1, 3.0),
                                      run_of("no-gather", 0.6, 0, 5.0)});
  EXPECT_TRUE(t.measured);
  EXPECT_DOUBLE_EQ(t.r(1, 1), 2.0);  // render costs of the first run
  EXPECT_DOUBLE_EQ(t.composite_per_image, 0.2);
  EXPECT_DOUBLE_EQ(t.multi_composite_per_image, 0.1);
  EXPECT_DOUBLE_EQ(t.gather_per_image, 0.05);
  EXPECT_THROW(CostTable::from_runs({}), std::invalid_argument);
}

}  // namespace
}  // namespace cinesched
