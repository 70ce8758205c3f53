#pragma once
/// @brief The Job-describing flags shared by the `render` and `plan` subcommands.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

#include "tasks/job.hpp"

namespace cinesched {

/// The flags as typed; `to_job` turns them into a Job once CLI11 validated them.
struct JobOptions {
  std::string workload = "imbalanced";
  std::string camera = "cinema";
  int images = 20;
  std::string type = "static";
  std::string resolution = "256x256";
  int cells = 64;
  std::string compositor = "direct-send";
  std::string budget = "unlimited";
  std::string policy = "traditional";
  std::string costs;  // run.json of an earlier run, for the adaptive policy
};

/// Registers --workload --camera --images --type --resolution --cells
/// --compositor --budget --policy, each validated so a bad value is a parse
/// error that names the flag and the allowed values. `allow_all` adds
/// "all" to --policy.
void add_job_options(CLI::App& app, JobOptions& options, bool allow_all);

/// Throws std::invalid_argument naming the field if a value is malformed.
Job to_job(const JobOptions& options);

/// Why `job`'s geometry on `ranks` ranks would not fit `memory_per_rank`
/// bytes in its largest block (workload_bytes), naming --cells and the most
/// cells that fit, or "".
std::string cells_memory_problem(const Job& job, int ranks, std::uint64_t memory_per_rank);

}  // namespace cinesched
