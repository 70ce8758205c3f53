#pragma once
/// @brief The `cinesched` subcommands; each returns the process exit code.
#include <CLI/CLI.hpp>
#include <functional>

#include "runtime/comm.hpp"

namespace cinesched {

/// Registers a subcommand; the returned function runs it after parsing.
using CommandRunner = std::function<int(const Comm& comm)>;

CommandRunner add_render_command(CLI::App& app);
CommandRunner add_plan_command(CLI::App& app);
CommandRunner add_replay_command(CLI::App& app);
CommandRunner add_synth_trace_command(CLI::App& app);

/// Exit code for bad input (usage, values, budgets that cannot fit).
inline constexpr int kUsageError = 2;
/// Exit code for a run that failed while running (a task threw on some rank).
inline constexpr int kRunFailed = 3;

}  // namespace cinesched
