#pragma once
/// @brief run_policy: one policy's steady-state run of a job, as `render` and `study` make it.
#include <nlohmann/json.hpp>

#include "runtime/comm.hpp"
#include "session/run_job.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

/// Runs `plan` (of `policy` for `job`) as `repeat` steps of one Session and
/// returns the last step's summary (run_job's: run.json on rank 0, empty
/// elsewhere); the steps before it are warm-ups, as an in situ code's
/// earlier time steps (RunOptions::warm_steps). A learning policy (adaptive) of a job without
/// measured costs learns from `baseline`, the summary of a run of another
/// policy of this job (rank 0's counts; null: it keeps its estimates), and is
/// planned again first. run.json gets paper_algorithm, batch_size,
/// policy_details and repeat. Collective; throws only cinesched::Error, on
/// every rank together, as run_job does.
nlohmann::ordered_json run_policy(const Comm& comm, Job job, PolicyPlan& plan, const Policy& policy,
                                  RunOptions options, int repeat,
                                  const nlohmann::ordered_json* baseline);

}  // namespace cinesched
