#include <iostream>
#include <new>

#include "policies/plan_size.hpp"
#include "policies/policy.hpp"
#include "render/mesh_file.hpp"
#include "runtime/node_memory.hpp"
#include "tasks/policy_plan.hpp"
#include "tools/commands.hpp"
#include "tools/job_options.hpp"

namespace cinesched {
namespace {

// What render would refuse of the job on `ranks` ranks before planning, and
// whether the plan and its printed form fit this rank's memory.
std::string plan_input_problem(const Job& job, const Policy& policy, int ranks,
                               std::uint64_t memory) {
  // The same check as render's, for the rank count planned for.
  if (std::string why = cells_problem(job.cells, ranks); !why.empty()) return why;
  if (job.workload.kind == WorkloadKind::mesh) {
    try {
      read_mesh(job.workload.mesh_path, job.workload.colour_by);
    } catch (const std::exception& e) {
      return std::string("--workload: ") + e.what();
    }
  }
  if (std::string why =
          plan_size_problem(policy, job.plan_request(ranks), memory, /*as_json=*/true);
      !why.empty())
    return "--ranks, --images: " + why;
  return {};
}

// The flags as typed.
struct PlanFlags {
  JobOptions job;
  int ranks = 2;
  std::string format = "json";
};

void add_plan_flags(CLI::App& cmd, PlanFlags& flags) {
  add_job_options(cmd, flags.job, false);
  cmd.add_option("--ranks", flags.ranks, "ranks the plan is for, 1..65536")
      ->capture_default_str()
      ->check(CLI::Range(1, 65536));
  cmd.add_option("--format", flags.format, "json | dot")
      ->capture_default_str()
      ->check(CLI::IsMember({"json", "dot"}));
}

}  // namespace

CommandRunner add_plan_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("plan", "print the plan (task DAG) a policy makes for a job");
  auto flags = std::make_shared<PlanFlags>();
  add_plan_flags(*cmd, *flags);
  return [flags](const Comm& comm) {
    const std::uint64_t memory = memory_per_rank(comm);
    std::string why;
    std::string text;
    try {
      const Job job = to_job(flags->job);
      const Policy& policy = find_policy(flags->job.policy);
      why = plan_input_problem(job, policy, flags->ranks, memory);
      if (why.empty()) {
        PolicyPlan p = make_plan_within(policy, job.plan_request(flags->ranks), memory);
        if (comm.rank() == 0) {
          try {
            text = flags->format == "json" ? p.plan.to_json() : p.plan.to_dot();
          } catch (const std::bad_alloc&) {
            throw PlanSizeError("--ranks, --images: out of memory printing the plan");
          }
        }
      }
    } catch (const std::exception& e) {
      why = e.what();
    }
    // Mesh files are read on every rank: the ranks agree.
    if (why = agreed_problem(comm, why); !why.empty()) {
      if (comm.rank() == 0) std::cerr << "cinesched plan: " << why << '\n';
      return kUsageError;
    }
    if (comm.rank() == 0) std::cout << text << '\n';
    return 0;
  };
}

}  // namespace cinesched
