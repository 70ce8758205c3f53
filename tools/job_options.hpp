#pragma once
/// @brief The Job-describing flags shared by the `render` and `plan` subcommands.
#include <CLI/CLI.hpp>
#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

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
  std::string composite_transport = "auto";
  std::string budget = "unlimited";
  std::string policy = "traditional";
  std::string costs;  // run.json of an earlier run, for the adaptive policy
  std::string colour_map = "viridis";
  std::string scalar_range = "auto";
  bool flat = false;
  std::string colour_by;
};

/// Wraps a parser that throws std::invalid_argument as a CLI11 validator, so
/// that its message reaches the user next to the flag's name.
template <class Parse>
CLI::Validator from_parser(std::string description, Parse parse) {
  return CLI::Validator(
      [parse](std::string& value) -> std::string {
        try {
          parse(value);
          return {};
        } catch (const std::invalid_argument& e) {
          return e.what();
        }
      },
      std::move(description));
}

/// Registers --workload --camera --images --type --resolution --cells
/// --compositor --composite-transport --budget --policy --colour-map --scalar-range --flat, each
/// validated so a bad value is a parse error that names the flag and the allowed values.
/// `allow_all` adds "all" to --policy.
void add_job_options(CLI::App& app, JobOptions& options, bool allow_all);

/// --policy's check: a policy's name (or "all" with `allow_all`), else the
/// allowed names.
CLI::Validator policy_validator(bool allow_all);

/// Throws std::invalid_argument naming the field if a value is malformed.
Job to_job(const JobOptions& options);

/// "auto" (unset) or "LO,HI" with finite LO < HI; throws std::invalid_argument
/// naming --scalar-range otherwise.
std::optional<std::array<float, 2>> parse_scalar_range(const std::string& text);

/// Why `job`'s geometry on `ranks` ranks would not fit `memory_per_rank`
/// bytes in its largest block (workload_bytes), naming --cells and the most
/// cells that fit, or "".
std::string cells_memory_problem(const Job& job, int ranks, std::uint64_t memory_per_rank);

}  // namespace cinesched
