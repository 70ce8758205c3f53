#include "study/policy_run.hpp"

#include <memory>

#include "tasks/measured_run.hpp"

namespace cinesched {

nlohmann::ordered_json run_policy(const Comm& comm, Job job, PolicyPlan& plan, const Policy& policy,
                                  RunOptions options, int repeat,
                                  const nlohmann::ordered_json* baseline) {
  // Replaying what this job measured, not estimates that know nothing of
  // this machine.
  if (policy.learns && !job.measured && baseline) {
    // Summaries live on rank 0; every rank must plan alike.
    const std::string first =
        broadcast_string(comm, comm.rank() == 0 ? baseline->dump() : std::string());
    // The same text on every rank, planned alike; agreed all the same, so
    // that a refusal is an Error on every rank.
    all_or_none(comm, "planning from this job's earlier run", [&] {
      job.measured = std::make_shared<MeasuredRun>(
          parse_measured_run(first, "this job's earlier run", std::nullopt));
      plan = policy.make_plan(job.plan_request(comm.size()));
      plan.plan.validate();
    });
  }
  if (comm.rank() == 0) {
    const Logger log = or_silent(options.log);
    log->info("policy {} ({} images, batch size {})", policy.name, job.images, plan.batch_size);
    if (plan.details.contains("why")) {
      log->info("{}: {}", policy.name, plan.details["why"].get<std::string>());
    }
  }
  options.extra["paper_algorithm"] = std::string(policy.paper_name);
  options.extra["batch_size"] = plan.batch_size;
  options.extra["policy_details"] = plan.details;
  options.extra["repeat"] = repeat;
  options.warm_steps = repeat - 1;
  return run_job(job, plan.plan, comm, options);
}

}  // namespace cinesched
