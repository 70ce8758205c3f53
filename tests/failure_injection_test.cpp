// A failure injected on one rank at every task of a small image plan, for
// every policy and compositor, under mpiexec: every rank must end the run
// with the same Error, naming the rank and task, within seconds (ctest's
// timeout catches a hang), and the executor must run the next plan.
//
// Local tasks fail by throwing before their body; collectives fail on the
// victim after their own messages completed (a CollectiveError), which
// leaves the victim's failure flag set while the other ranks' next
// collective agreement is due: the pattern that once let a rank skip a
// collective its peers entered.
#include <gtest/gtest.h>
#include <mpi.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <memory>
#include <string>

#include "composite/compositor.hpp"
#include "policies/policy.hpp"
#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"
#include "runtime/error.hpp"
#include "runtime/executor.hpp"
#include "tasks/image_tasks.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {
namespace {

constexpr int kImages = 3, kSize = 24;
const Box kBounds{{-1, -1, -1}, {1, 1, 1}};

// Wraps every body so that task `victim_task` fails on `victim_rank`.
TaskBodies failing_at(const TaskBodies& bodies, const Plan& plan, TaskId victim_task,
                      int victim_rank) {
  TaskBodies wrapped;
  for (const auto& [kind, body] : bodies) {
    wrapped[kind] = [&plan, body, victim_task, victim_rank](TaskContext& ctx) {
      const bool victim = ctx.id() == victim_task && ctx.rank() == victim_rank;
      if (victim && !plan.task(victim_task).collective())
        throw std::runtime_error("injected before the body");
      body(ctx);
      if (victim) throw CollectiveError("injected after the collective's messages");
    };
  }
  return wrapped;
}

struct Case {
  std::string policy;
  CompositorKind compositor;
};

class EveryTaskFails : public testing::TestWithParam<Case> {};

TEST_P(EveryTaskFails, OnOneRankIsTheSameErrorOnEveryRank) {
  Comm comm(MPI_COMM_WORLD);
  const int P = comm.size(), victim_rank = P - 1;
  Job job;
  job.images = kImages;
  job.width = job.height = kSize;
  job.cells = 8;
  job.compositor.algorithm = GetParam().compositor;
  const PlanRequest request = job.plan_request(P);
  const PolicyPlan planned = find_policy(GetParam().policy).make_plan(request);
  const Plan& plan = planned.plan;

  const Decomposition blocks(P, job.cells, kBounds);
  const TriangleMesh mesh = build_workload(parse_workload("imbalanced"), blocks, comm.rank());
  Executor exec(comm, {.threads = 1});
  std::unique_ptr<Renderer> renderer;
  exec.arena().execute([&] { renderer = std::make_unique<Renderer>(mesh.view()); });
  const std::vector<View> views = make_views(CameraSetKind::cinema, kImages, kBounds, kSize, kSize);
  CompositeContext compositing(exec.comm(), 0);
  ImageOutput output;
  output.on_image = [](int, const Image&) {};

  int injected = 0;
  for (TaskId t = 0; t < plan.tasks().size(); ++t) {
    if (!plan.task(t).runs_on(victim_rank)) continue;
    ++injected;
    ImageTaskCounters counters;
    const TaskBodies bodies =
        image_task_bodies(request, *renderer, views, {}, compositing, output, counters);
    const auto start = std::chrono::steady_clock::now();
    try {
      exec.run(plan, failing_at(bodies, plan, t, victim_rank));
      ADD_FAILURE() << "the run of " << plan.task(t).name << " returned";
    } catch (const Error& e) {
      EXPECT_EQ(e.rank(), victim_rank) << plan.task(t).name;
      EXPECT_EQ(e.task(), plan.task(t).name);
      EXPECT_NE(e.message().find("injected"), std::string::npos) << e.message();
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(seconds, 5.0) << plan.task(t).name;
  }
  EXPECT_GT(injected, 0);
  // The executor stays usable: the same plan without a failure.
  ImageTaskCounters counters;
  EXPECT_NO_THROW(exec.run(
      plan, image_task_bodies(request, *renderer, views, {}, compositing, output, counters)));
}

std::vector<Case> every_case() {
  std::vector<Case> cases;
  for (const Policy& p : policies()) {
    if (p.learns) continue;  // adaptive plans as one of the others
    for (CompositorKind k :
         {CompositorKind::direct_send, CompositorKind::binary_swap, CompositorKind::radix_k})
      cases.push_back({std::string(p.name), k});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(PolicyAndCompositor, EveryTaskFails, testing::ValuesIn(every_case()),
                         [](const testing::TestParamInfo<Case>& info) {
                           std::string name =
                               info.param.policy + "_" + std::to_string(int(info.param.compositor));
                           for (char& c : name)
                             if (c == '-') c = '_';
                           return name;
                         });

}  // namespace
}  // namespace cinesched
