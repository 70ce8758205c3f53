#pragma once
/// @brief The paper's cost model: equations (1)-(4), batched, fed with R and C costs.
#include <string_view>

#include "tasks/cost_table.hpp"
#include "tasks/job.hpp"

namespace cinesched {

/// Machine constants for estimating costs that were not measured.
struct MachineModel {
  double seconds_per_ray = 1.0 / 30e6;  // Embree, one thread, mixed hits and misses
  double bandwidth_bytes_per_second = 2e9;  // encoded pixels through MPI, compositing included
  double latency_seconds = 30e-6;  // one message
};

/// Costs of `job` on `ranks`: the job's measured costs where they fit its
/// shape (same ranks and images), the model's estimate for the rest.
CostTable job_costs(const Job& job, int ranks, const MachineModel& machine = {});

/// Predicted seconds of a policy with batches of k images (k = n: unbatched):
///   traditional            sum_i (max_p R(p,i) + C_i)                      (1)
///   render-then-composite  sum_b (max_p sum_{i in b} R(p,i) + sum_b C_i)   (2)
///   multi-composite        sum_b (max_p sum_{i in b} R(p,i) + C_b + G_b)   (3)
///   no-gather              sum_b (max_p sum_{i in b} R(p,i) + C*_b)        (4)
///   pipelined              (4) with batch b+1's renders hidden under batch b's composite
double predict_seconds(std::string_view policy, const CostTable& costs, int k);

}  // namespace cinesched
