// Policies are pure: their plans, batch sizes and predictions checked
// without MPI.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "policies/plan_size.hpp"
#include "policies/policy.hpp"
#include "policies/prediction.hpp"
#include "tasks/image_cost_model.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/policy_plan.hpp"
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
        PolicyPlan p = policy.make_plan(job_of(images).plan_request(ranks));
        EXPECT_NO_THROW(p.plan.validate()) << policy.name << " P=" << ranks << " n=" << images;
        EXPECT_EQ(count_kind(p.plan, kinds::render), ranks * images) << policy.name;
      }
    }
  }
}

TEST(Policies, TraditionalRendersImageIPlusOneOnlyAfterCompositingImageI) {
  PolicyPlan p = find_policy("traditional").make_plan(job_of(4).plan_request(3));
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
    PolicyPlan p = find_policy(name).make_plan(job_of(10).plan_request(4));
    EXPECT_EQ(p.batch_size, 10) << name;
    for (const Task& t : p.plan.tasks()) {
      if (t.kind == kinds::render) {
        EXPECT_TRUE(t.after.empty()) << name << " " << t.name;
      }
    }
  }
  EXPECT_EQ(count_kind(find_policy("multi-composite").make_plan(job_of(10).plan_request(4)).plan,
                       kinds::gather),
            1);
  EXPECT_EQ(count_kind(find_policy("no-gather").make_plan(job_of(10).plan_request(4)).plan,
                       kinds::gather),
            0);
}

// The paper's A2 has one barrier between all renders and the first
// composite; render-composite-overlap lets C(i) start once image i is rendered.
TEST(Policies, RenderThenCompositeWaitsForEveryRenderBeforeItsFirstComposite) {
  const Plan a2 = find_policy("render-then-composite").make_plan(job_of(5).plan_request(3)).plan;
  const Plan overlap =
      find_policy("render-composite-overlap").make_plan(job_of(5).plan_request(3)).plan;
  int composites = 0;
  for (const Task& t : a2.tasks()) {
    if (t.kind != kinds::composite) continue;
    if (composites++ == 0) {
      ASSERT_EQ(t.after.size(), 15u);  // R(p,i) of 5 images on 3 ranks
      for (TaskId dep : t.after) EXPECT_EQ(a2.task(dep).kind, kinds::render);
    } else {
      EXPECT_TRUE(t.after.empty()) << t.name;  // collectives run in plan order anyway
    }
  }
  EXPECT_EQ(composites, 5);
  for (const Task& t : overlap.tasks()) EXPECT_TRUE(t.after.empty()) << t.name;
  EXPECT_EQ(count_kind(overlap, kinds::composite), 5);
}

// A3 gathers images that its composite left on their owners; with fewer
// images than the schedule has members every image straddles ranks, and
// each part goes to rank 0 in the composite itself instead of moving twice.
TEST(Policies, MultiCompositeMovesEachPartOnce) {
  const auto owners_of = [](const Plan& plan) {
    std::vector<int> owners;
    for (const Task& t : plan.tasks()) {
      if (t.kind != kinds::multi_composite) continue;
      for (DataId d : t.outputs) owners.push_back(plan.data()[d].rank);
    }
    return owners;
  };
  const Plan whole = find_policy("multi-composite").make_plan(job_of(7).plan_request(4)).plan;
  EXPECT_EQ(owners_of(whole), (std::vector<int>{0, 1, 2, 3, 0, 1, 2}));
  EXPECT_EQ(count_kind(whole, kinds::gather), 1);

  const Plan straddling = find_policy("multi-composite").make_plan(job_of(3).plan_request(4)).plan;
  EXPECT_EQ(owners_of(straddling), std::vector<int>(3, 0));
  EXPECT_EQ(count_kind(straddling, kinds::gather), 0);
  EXPECT_EQ(count_kind(straddling, kinds::write), 1);

  Job folding = job_of(4);  // binary swap folds 6 ranks into 4 members
  folding.compositor.algorithm = CompositorKind::binary_swap;
  EXPECT_EQ(count_kind(find_policy("multi-composite").make_plan(folding.plan_request(6)).plan,
                       kinds::gather),
            1);
  folding.images = 3;
  EXPECT_EQ(count_kind(find_policy("multi-composite").make_plan(folding.plan_request(6)).plan,
                       kinds::gather),
            0);
}

TEST(Policies, NoGatherWritesEachImageOnItsOwner) {
  PolicyPlan p = find_policy("no-gather").make_plan(job_of(7).plan_request(3));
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
    PolicyPlan p = find_policy("no-gather").make_plan(job.plan_request(4));
    EXPECT_LE(p.batch_size, previous);
    previous = p.batch_size;
    for (int r = 0; r < 4; ++r) EXPECT_LE(p.plan.sequential_peak(r), job.budget_bytes);
  }
  EXPECT_LT(previous, 20);
}

TEST(Policies, PipelinedHasNoBarrierBetweenBatches) {
  PolicyPlan p = find_policy("pipelined").make_plan(job_of(16).plan_request(2));
  EXPECT_EQ(p.batch_size, 4);
  for (const Task& t : p.plan.tasks()) {
    if (t.kind == kinds::render) {
      EXPECT_TRUE(t.after.empty());
    }
  }
  EXPECT_EQ(count_kind(p.plan, kinds::multi_composite), 4);
}

TEST(Adaptive, ChoosesTheLeastSimulatedAndSaysWhy) {
  Job job = job_of(8);
  PolicyPlan p = find_policy("adaptive").make_plan(job.plan_request(4));
  ASSERT_TRUE(p.details.contains("chosen_policy"));
  EXPECT_EQ(p.details["costs"], "estimated");
  std::string chosen = p.details["chosen_policy"];
  double best = p.details["predictions"][chosen]["predicted_seconds"];
  EXPECT_EQ(p.details["predictions"].size(), policies().size() - 1);
  for (auto& [name, pred] : p.details["predictions"].items()) {
    EXPECT_LE(best, pred["predicted_seconds"].get<double>()) << name;
  }
  EXPECT_NE(p.details["why"].get<std::string>().find(chosen), std::string::npos);
}

// A measured run of 2 images on 2 ranks: rank 0 is slow on image 0, rank 1
// on image 1, so A1 waits for the slow rank twice and the batched policies
// once; writing costs nothing. Adaptive must then not pick A1, and its
// prediction for A1 is the per-image barrier's sum.
TEST(Adaptive, ReplaysItsCandidatesOnMeasuredCosts) {
  Job job = job_of(2);
  auto run = std::make_shared<MeasuredRun>();
  run->source = "run.json";
  run->job = job;
  run->ranks = 2;
  run->render = {1.0, 0.0, 0.0, 1.0};
  run->active_pixels.assign(4, 0.0);  // nothing to composite
  job.measured = run;
  PolicyPlan p = find_policy("adaptive").make_plan(job.plan_request(2));
  EXPECT_EQ(p.details["costs"], "measured");
  EXPECT_NE(p.details["chosen_policy"], "traditional");
  const double a1 = p.details["predictions"]["traditional"]["predicted_seconds"];
  const double a4 = p.details["predictions"]["no-gather"]["predicted_seconds"];
  EXPECT_NEAR(a1, 2.0, 1e-3);  // collectives of empty images cost only latency
  EXPECT_NEAR(a4, 1.0, 1e-3);
  // Another rank count than measured: the estimate, not the measurement.
  EXPECT_EQ(find_policy("adaptive").make_plan(job.plan_request(4)).details["costs"], "estimated");
}

// One model replays every candidate plan (adaptive, replay --policy all).
// Plans number their tasks alike: no-gather's multi-image composite has the
// TaskId of one of render-then-composite's C(i), and must still cost its
// whole batch.
TEST(ImageCostModel, EveryPlansCollectivesCostTheirOwnBatch) {
  Job job = job_of(8);
  job.width = job.height = 256;  // enough pixels for the batch to outweigh a round's latency
  MeasuredRun run;
  run.source = "run.json";
  run.job = job;
  run.ranks = 2;
  run.render.assign(16, 0.01);
  run.active_pixels.assign(16, double(job.width * job.height));
  const NetworkModel network = network_preset("shared-memory");
  const ImageCostModel shared(run, network);
  const Plan a1 = find_policy("render-then-composite").make_plan(job.plan_request(2)).plan;
  const Plan a4 = find_policy("no-gather").make_plan(job.plan_request(2)).plan;
  std::vector<bool> collective_in_a1(a1.tasks().size() + a4.tasks().size(), false);
  for (TaskId id : a1.collectives()) {
    shared.seconds(a1, id, 0);
    collective_in_a1[id] = true;
  }
  double one_image = shared.seconds(a1, a1.collectives().front(), 0);
  bool same_id = false;
  for (TaskId id : a4.collectives()) {
    same_id = same_id || collective_in_a1[id];
    const ImageCostModel fresh(run, network);
    EXPECT_DOUBLE_EQ(shared.seconds(a4, id, 0), fresh.seconds(a4, id, 0)) << a4.task(id).name;
    EXPECT_GT(shared.seconds(a4, id, 0), 4 * one_image) << a4.task(id).name;
  }
  ASSERT_TRUE(same_id) << "the plans no longer share a collective's TaskId: the test shows nothing";
}

// A plan is sized before it is built: plan --ranks 65536 --images 100000 was
// killed at 24 GB, --ranks 8192 --images 1000 ended in a bare bad_alloc.
TEST(PlanSize, APlanBeyondTheLimitOrTheMemoryIsRefusedBeforeItIsBuilt) {
  const Policy& traditional = find_policy("traditional");
  const std::uint64_t lots = std::uint64_t(1) << 50;
  EXPECT_EQ(plan_size_problem(traditional, job_of(100000).plan_request(65536), lots),
            "65536 ranks x 100000 images make a plan of 6553600000 render tasks, more than the "
            "16777216 a plan may hold");
  // The builder itself refuses it, whoever calls a policy.
  EXPECT_THROW(traditional.make_plan(job_of(100000).plan_request(65536)), std::invalid_argument);
  const std::uint64_t gib16 = std::uint64_t(16) << 30;
  const std::string why =
      plan_size_problem(traditional, job_of(1000).plan_request(8192), gib16, true);
  EXPECT_NE(why.find("8192 ranks x 1000 images make a plan of 8192000 render tasks, which takes "
                     "about"),
            std::string::npos)
      << why;
  EXPECT_NE(why.find("of the 16.0 GiB (17179869184 bytes) of memory per rank here"),
            std::string::npos)
      << why;
  EXPECT_THROW(make_plan_within(traditional, job_of(1000).plan_request(8192), gib16 / 4),
               PlanSizeError);
  // The adaptive policy holds its candidates' plans at once.
  EXPECT_GT(plan_build_bytes(find_policy("adaptive"), job_of(100).plan_request(64)),
            2 * plan_build_bytes(traditional, job_of(100).plan_request(64)));
  // What fits is built, and its estimate bounds what it holds: the tasks
  // and items alone (their strings and vectors on top) stay below it.
  const PolicyPlan p = make_plan_within(traditional, job_of(100).plan_request(64), gib16);
  EXPECT_EQ(count_kind(p.plan, kinds::render), 6400);
  const std::uint64_t structs =
      p.plan.tasks().size() * sizeof(Task) + p.plan.data().size() * sizeof(DataItem);
  EXPECT_LT(structs, plan_build_bytes(traditional, job_of(100).plan_request(64)));
}

// The images a plan holds at once in its own order must fit the share of a
// rank's memory they may take: render --images 8 --resolution 16384x16384
// ran 35 s before it ended in std::bad_alloc.
TEST(PlanSize, ImagesThatCannotFitARanksMemoryAreRefusedNamingTheirSize) {
  Job job = job_of(8);
  job.width = job.height = 16384;
  const PlanRequest request = job.plan_request(2);
  const PolicyPlan p = find_policy("traditional").make_plan(request);
  const std::uint64_t memory = std::uint64_t(11800) << 20;  // 23.5 GiB over 2 ranks
  const std::string why = plan_memory_problem(request, p.plan, 0, memory);
  EXPECT_NE(why.find("16384x16384 static images: the plan holds"), std::string::npos) << why;
  EXPECT_NE(why.find("(2.0 GiB (2147483648 bytes) per image"), std::string::npos) << why;
  // The bound is the plan's own least peak against kImageMemoryShare.
  const std::uint64_t peak = p.plan.sequential_peak(0);
  EXPECT_EQ(
      plan_memory_problem(request, p.plan, 0, std::uint64_t(double(peak) / kImageMemoryShare) + 1),
      "");
  EXPECT_NE(
      plan_memory_problem(request, p.plan, 0, std::uint64_t(double(peak) / kImageMemoryShare) - 2),
      "");
}

// Predictions stay what they were while the model is made faster: every
// candidate's simulated seconds on varied measured runs (spans, imbalance,
// folding, budgets, each compositor) and adaptive's choice, bit for bit as
// the straightforward model gave them (docs/PERFORMANCE.md, "Adaptive and
// replay at 4096 ranks"). A change of the model itself (what a round scans)
// changes them on purpose, with the values printed by the new model: the
// waiting collective's poll (kCollectiveWaitShare) made the policies whose
// collectives wait beside local tasks slower (render-composite-overlap and
// pipelined, by 0.1-4.9 %; adaptive then picks no-gather on two cases); the
// estimate's ranks arrive together and never wait.
struct GoldenCase {
  const char* name;
  int ranks, images, width, height;
  ImageType type;
  CompositorKind compositor;
  int budget_images;            // 0: unlimited
  std::vector<double> seconds;  // per policy, in policies() order
};

MeasuredRun varied_run(const GoldenCase& c) {
  std::mt19937_64 random(std::uint64_t(c.ranks) * 1000 + c.images);
  auto uniform = [&] { return double(random() >> 11) * 0x1p-53; };
  MeasuredRun run;
  run.source = "trace";
  run.job = job_of(c.images);
  run.job.width = c.width;
  run.job.height = c.height;
  run.job.type = c.type;
  run.job.compositor.algorithm = c.compositor;
  if (c.budget_images > 0) {
    run.job.budget_bytes = std::uint64_t(c.budget_images) * run.job.image_bytes();
  }
  run.ranks = c.ranks;
  run.threads = 2;
  run.cores_per_rank = 1;
  const double pixels = double(c.width) * c.height;
  for (int p = 0; p < c.ranks; ++p) {
    for (int i = 0; i < c.images; ++i) {
      run.render.push_back(0.01 + 0.05 * uniform() * (p % 3 == 0 ? 3 : 1));
      const double span = std::floor(pixels * (0.05 + 0.5 * uniform()));
      const double first = std::floor((pixels - span) * uniform());
      run.written_pixels.push_back(span);
      run.written_first.push_back(first);
      run.active_pixels.push_back(std::floor(span * uniform()));
    }
  }
  run.write_seconds_per_image = 0.004;
  return run;
}

// The simulated machine shares a core with a collective at the run's share
// (kCollectiveCoreShare unless given): a smaller share predicts the local
// tasks beside a collective faster.
TEST(Prediction, TheMachineSharesACoreAtTheRunsCollectiveShare) {
  const GoldenCase c{"direct-send, 8 ranks",      8, 12, 64, 48, ImageType::static_color,
                     CompositorKind::direct_send, 0, {}};
  MeasuredRun run = varied_run(c);
  EXPECT_EQ(machine_of(run).collective_threads, kCollectiveCoreShare);
  const ImageCostModel costs(run, network_preset("shared-memory"));
  const double assumed = predict(find_policy("pipelined"), run, costs).result.seconds;
  run.collective_core_share = 0.1;
  EXPECT_EQ(machine_of(run).collective_threads, 0.1);
  const ImageCostModel measured_costs(run, network_preset("shared-memory"));
  EXPECT_LT(predict(find_policy("pipelined"), run, measured_costs).result.seconds, assumed);
}

// The simulated machine polls a core while a collective waits for its last
// rank at the run's wait share (kCollectiveWaitShare unless given): no share
// predicts a plan whose collectives wait beside local tasks faster.
TEST(Prediction, TheMachinePollsACoreAtTheRunsWaitShareWhileACollectiveWaits) {
  const GoldenCase c{"direct-send, 8 ranks",      8, 12, 64, 48, ImageType::static_color,
                     CompositorKind::direct_send, 0, {}};
  MeasuredRun run = varied_run(c);
  EXPECT_EQ(machine_of(run).waiting_collective_threads, kCollectiveWaitShare);
  const ImageCostModel costs(run, network_preset("shared-memory"));
  const double polled = predict(find_policy("render-composite-overlap"), run, costs).result.seconds;
  run.collective_wait_share = 0;
  EXPECT_EQ(machine_of(run).waiting_collective_threads, 0);
  const ImageCostModel idle_costs(run, network_preset("shared-memory"));
  EXPECT_LT(predict(find_policy("render-composite-overlap"), run, idle_costs).result.seconds,
            polled);
}

TEST(Prediction, CandidatesPredictWhatTheyPredictedBitForBit) {
  // clang-format off
  const GoldenCase cases[] = {
      {"direct-send, 64 ranks", 64, 24, 128, 96, ImageType::static_color,
       CompositorKind::direct_send, 0,
       {0x1.d7b9d26b4d97ap+1, 0x1.40428e2e625c7p+1, 0x1.40140d30373fbp+1, 0x1.345a9f5bef58ep+1,
        0x1.434c45e5908a6p+1, 0x1.3942db56a2573p+1, 0x1.345a9f5bef58ep+1}},
      {"radix-k, 48 ranks, a 6-image budget", 48, 30, 96, 64, ImageType::explorable,
       CompositorKind::radix_k, 6,
       {0x1.23525ef0db1bp+2, 0x1.0e455088b90dap+2, 0x1.23525ef0db1bp+2, 0x1.229165050e474p+2,
        0x1.0c7ad0372e834p+2, 0x1.1138c0b77cb6cp+2, 0x1.0c7ad0372e834p+2}},
      {"binary-swap, 100 ranks (folding)", 100, 12, 80, 80, ImageType::static_color,
       CompositorKind::binary_swap, 0,
       {0x1.e3ffd0d9413aap+0, 0x1.64bb9907b094p+0, 0x1.64efb818f680ep+0, 0x1.59a39104183e8p+0,
        0x1.5f7e76d2e52dp+0, 0x1.5c4c8375ec07ep+0, 0x1.59a39104183e8p+0}},
  };
  // clang-format on
  for (const GoldenCase& c : cases) {
    const MeasuredRun run = varied_run(c);
    const ImageCostModel costs(run, network_preset("cab"));
    ASSERT_EQ(c.seconds.size(), policies().size());
    for (std::size_t k = 0; k < policies().size(); ++k) {
      const Policy& p = policies()[k];
      EXPECT_EQ(predict(p, run, costs).result.seconds, c.seconds[k]) << c.name << ", " << p.name;
    }
  }
  // The estimate at the paper's scale, as `plan --policy adaptive` makes it.
  Job job;
  job.images = 100;
  job.width = job.height = 512;
  const PolicyPlan p = find_policy("adaptive").make_plan(job.plan_request(512));
  EXPECT_EQ(p.details["chosen_policy"], "pipelined");
  const std::pair<const char*, double> estimated[] = {
      {"traditional", 0x1.26ef6ad45e7e9p+0},
      {"render-then-composite", 0x1.26ef6ad45e7e6p+0},
      {"multi-composite", 0x1.488ed204bbb57p+0},
      {"no-gather", 0x1.ef48933dce3cp-1},
      {"render-composite-overlap", 0x1.1562203ef312ep+0},
      {"pipelined", 0x1.cccb87fce2bcep-1}};
  for (const auto& [name, seconds] : estimated) {
    EXPECT_EQ(p.details["predictions"][name]["predicted_seconds"].get<double>(), seconds) << name;
  }
}

}  // namespace
}  // namespace cinesched
