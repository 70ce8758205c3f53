// The study's input checked whole before its directory is made: what the
// runs would otherwise find one configuration at a time, after results were
// written and a rerun is refused.
#include <fmt/format.h>

#include <map>
#include <set>

#include "policies/plan_size.hpp"
#include "policies/policy.hpp"
#include "render/mesh_file.hpp"
#include "runtime/error.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/node_memory.hpp"
#include "study/study.hpp"

namespace cinesched {
namespace {

std::string describe(const StudyConfiguration& c, const std::string& policy) {
  return fmt::format("phase '{}': {} on {} {} images of {} at {} ranks, budget {}", c.phase->name,
                     policy, c.images, c.image_type, c.resolution, c.ranks, c.budget);
}

// Every mesh file the config names, read here as the runs will read it.
std::string mesh_problem(const StudyConfig& config) {
  std::set<std::string> read;
  for (const StudyPhase& p : config.phases) {
    for (const std::string& w : p.workloads) {
      const WorkloadSpec spec = parse_workload(w);
      if (spec.kind != WorkloadKind::mesh || !read.insert(w).second) continue;
      try {
        read_mesh(spec.mesh_path, spec.colour_by);
      } catch (const std::exception& e) {
        return fmt::format("phase '{}': workloads: '{}': {}", p.name, w, e.what());
      }
    }
  }
  return {};
}

// Rank 0's check of every plan: its size, and where it can be refused (a
// budget, the images of a measured run on this node), each plan made once.
std::string plan_problem(const StudyConfig& config, int launched_ranks,
                         std::uint64_t measured_memory) {
  std::set<std::string> planned;
  for (const StudyConfiguration& c : study_configurations(config, launched_ranks)) {
    const Job job = study_job(c, config);
    const PlanRequest request = job.plan_request(c.ranks);
    // Measured runs are on every rank; simulated ones on rank 0 alone.
    const std::uint64_t memory = c.measured ? measured_memory : node_memory_bytes();
    for (const std::string& name : c.phase->policies) {
      const Policy& policy = find_policy(name);
      if (std::string why = plan_size_problem(policy, request, memory); !why.empty())
        return describe(c, name) + ": " + why;
      if (!c.measured && c.budget == "unlimited") continue;
      // The plan does not depend on the workload and camera, except the
      // costs a learning policy plans from.
      const std::string key =
          fmt::format("{}|{}|{}|{}|{}|{}|{}", name, c.images, c.image_type, c.resolution, c.ranks,
                      c.budget, policy.learns ? c.workload + "|" + c.camera : std::string());
      if (!planned.insert(key).second) continue;
      try {
        const PolicyPlan p = make_plan_within(policy, request, memory);
        for (int r = 0; c.measured && r < c.ranks; ++r) {
          if (std::string why = plan_memory_problem(request, p.plan, r, memory); !why.empty())
            return describe(c, name) + ": resolutions: " + why;
        }
      } catch (const BudgetError& e) {
        return describe(c, name) + ": budgets: " + e.what();
      } catch (const std::exception& e) {
        return describe(c, name) + ": " + error_text(e);
      }
    }
  }
  return {};
}

}  // namespace

std::string study_input_problem(const Comm& comm, const StudyConfig& config) {
  const std::uint64_t memory = memory_per_rank(comm);
  std::string why;
  try {
    all_or_none(comm, "reading the mesh files", [&] {
      if (std::string problem = mesh_problem(config); !problem.empty())
        throw std::invalid_argument(problem);
    });
  } catch (const Error& e) {
    why = e.rank() == 0 ? e.message() : fmt::format("rank {}: {}", e.rank(), e.message());
  }
  if (why.empty() && comm.rank() == 0) why = plan_problem(config, comm.size(), memory);
  return broadcast_string(comm, why);
}

}  // namespace cinesched
