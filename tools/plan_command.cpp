#include <iostream>

#include "policies/policy.hpp"
#include "tasks/policy_plan.hpp"
#include "tools/commands.hpp"
#include "tools/job_options.hpp"

namespace cinesched {

CommandRunner add_plan_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("plan", "print the plan (task DAG) a policy makes for a job");
  struct State {
    JobOptions job;
    int ranks = 2;
    std::string format = "json";
  };
  auto state = std::make_shared<State>();
  add_job_options(*cmd, state->job, false);
  cmd->add_option("--ranks", state->ranks, "ranks the plan is for, 1..65536")
      ->capture_default_str()
      ->check(CLI::Range(1, 65536));
  cmd->add_option("--format", state->format, "json | dot")
      ->capture_default_str()
      ->check(CLI::IsMember({"json", "dot"}));
  return [state](const Comm& comm) {
    try {
      Job job = to_job(state->job);
      // The same check as render's, for the rank count planned for.
      if (std::string why = cells_problem(job.cells, state->ranks); !why.empty()) {
        throw std::invalid_argument(why);
      }
      PolicyPlan p = find_policy(state->job.policy).make_plan(job.plan_request(state->ranks));
      p.plan.validate();
      if (comm.rank() == 0)
        std::cout << (state->format == "json" ? p.plan.to_json() : p.plan.to_dot()) << '\n';
      return 0;
    } catch (const std::exception& e) {
      if (comm.rank() == 0) std::cerr << "cinesched plan: " << e.what() << '\n';
      return kUsageError;
    }
  };
}

}  // namespace cinesched
