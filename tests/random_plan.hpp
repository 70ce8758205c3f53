#pragma once
/// @brief Random plans for the scheduler's and the simulator's property tests.
#include <random>
#include <string>
#include <vector>

#include "runtime/plan.hpp"

namespace cinesched {

// Random plans over 1-4 ranks: local chains and fans, collectives reading
// and writing on every rank, `after` edges of every placement.
inline Plan random_plan(std::mt19937& rng) {
  const int ranks = 1 + int(rng() % 4);
  Plan plan(ranks);
  std::vector<std::vector<DataId>> live(ranks);
  std::vector<std::vector<TaskId>> on_rank(ranks);
  std::vector<TaskId> collectives;
  const int n = 10 + int(rng() % 50);
  for (int t = 0; t < n; ++t) {
    Task task{.kind = rng() % 2 ? "a" : "b", .name = "T" + std::to_string(t)};
    const bool collective = rng() % 5 == 0;
    task.rank = collective ? kCollective : int(rng() % ranks);
    for (int r = 0; r < ranks; ++r) {
      if (!task.runs_on(r)) continue;
      while (!live[r].empty() && rng() % 2) {
        task.inputs.push_back(live[r].back());
        live[r].pop_back();
      }
      if (rng() % 4 != 0) {
        DataId d = plan.add_data(task.name + "@" + std::to_string(r), r, 1 + rng() % 100);
        task.outputs.push_back(d);
        live[r].push_back(d);
      }
      if (!on_rank[r].empty() && rng() % 4 == 0) {
        task.after.push_back(on_rank[r][rng() % on_rank[r].size()]);
      }
    }
    if (!collectives.empty() && rng() % 4 == 0) {
      task.after.push_back(collectives[rng() % collectives.size()]);
    }
    task.scratch_bytes = rng() % 20;
    task.priority = int(rng() % 3);
    TaskId id = plan.add_task(std::move(task));
    if (collective) {
      collectives.push_back(id);
    } else {
      on_rank[plan.task(id).rank].push_back(id);
    }
  }
  return plan;
}

// The dependencies of task `id` on rank `r`, as the Executor sees them.
inline std::vector<TaskId> dependencies_on(const Plan& plan, TaskId id, int r) {
  std::vector<TaskId> deps;
  for (DataId in : plan.task(id).inputs) {
    if (plan.data()[in].rank == r) deps.push_back(plan.producer(in));
  }
  for (TaskId dep : plan.task(id).after) {
    if (plan.task(dep).runs_on(r)) deps.push_back(dep);
  }
  return deps;
}

}  // namespace cinesched
