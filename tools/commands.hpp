#pragma once
/// @brief The `cinesched` subcommands; each returns the process exit code.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "runtime/comm.hpp"

namespace cinesched {

/// Registers a subcommand; the returned function runs it after parsing.
///
/// Each command file has one shape: a `...Flags` struct of the flags as
/// typed and `add_..._flags` that declares them; then the steps the runner
/// calls in order, data flowing one way: the flags checked into the
/// library's values (a problem is exit code 2, before any output), the
/// outputs claimed, the run (a failure is exit code 3), what is printed.
using CommandRunner = std::function<int(const Comm& comm)>;

CommandRunner add_render_command(CLI::App& app);
CommandRunner add_plan_command(CLI::App& app);
CommandRunner add_replay_command(CLI::App& app);
CommandRunner add_synth_trace_command(CLI::App& app);
CommandRunner add_study_command(CLI::App& app);
CommandRunner add_recolour_command(CLI::App& app);

/// The problem the lowest rank that has one found with its input, on every
/// rank ("rank K: " before it when K is not 0), or "" (collective): checks
/// that read files may see them differently on a rank that started late.
std::string agreed_problem(const Comm& comm, const std::string& problem);

/// Exit codes, the same for every subcommand (docs/RELIABILITY.md):
/// 0 done; 2 bad input (usage, values, files, budgets that cannot fit),
/// found before anything is written; 3 a run that failed while running (a
/// task, a write, a rank lost), after which no partial output is left.
inline constexpr int kUsageError = 2;
inline constexpr int kRunFailed = 3;

}  // namespace cinesched
