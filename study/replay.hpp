#pragma once
/// @brief replay: a recorded run's costs through other policies' plans, in
/// virtual time, with every assumption the predictions rest on.
///
/// The input is a `render --trace` file, a run.json or a synth-trace file
/// (tasks/measured_run.hpp). Each chosen policy's plan for the recorded job
/// runs in the simulator (policies/prediction.hpp) on a machine of
/// `ranks` ranks with `threads` workers sharing `cores_per_rank` cores under
/// `budget`, compositing with `compositor` over `network`. Those settings
/// are the recorded run's unless options override them; a synth-trace file
/// records only its compositor (direct-send if none) and gets one thread on one core, no
/// budget and the paper's machine (kPaperMachineNetwork). Each prediction
/// carries them under "assumptions" (kReplayFormat), so that no number
/// stands without them.
///
/// A trace or run.json of a real run also replays the policy that ran, on
/// the recorded settings, and compares it with what the run took
/// (ReplayCheck): more than kReplayCheckTolerance apart, the model does not
/// describe this run (a busy machine while it was recorded, a network model
/// of another machine), and every other prediction inherits that error.
///
/// Example:
///   ReplayResult r = replay("a1-trace.json", {.policy = "all", .compositor = "radix-k"});
///   for (const auto& p : r.predictions) fmt::print("{} {}\n", p["policy"], p["total_seconds"]);
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "composite/composite_cost.hpp"
#include "runtime/observer.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/policy.hpp"

namespace cinesched {

/// The version of replay's JSON output (docs/schema/replay.schema.json).
inline constexpr int kReplayFormat = 1;
/// Replayed and recorded time of the recorded policy further apart than
/// this (relative to the recorded time) make a warning.
inline constexpr double kReplayCheckTolerance = 0.10;
/// A recorded run that lost more than this share of its time to other
/// processes on its machine makes a warning.
inline constexpr double kReplayDisturbedTolerance = 0.05;

struct ReplayOptions {
  std::string policy = "all";  // a policy's name, or "all"
  std::optional<int> ranks;    // default: the recorded count (a synth-trace file may hold several)
  std::optional<std::uint64_t> budget_bytes;
  std::optional<int> threads;
  std::optional<double> cores_per_rank;  // 0: a core per thread
  /// A preset's name or a JSON file of NetworkModel's fields; "" for
  /// default_network (this node's fitted to the run, or the paper's machine).
  std::string network;
  /// direct-send, binary-swap or radix-k; "" for the recorded one.
  std::string compositor;
};

/// The replay of the recorded policy on the recorded settings beside what
/// the recorded run took.
struct ReplayCheck {
  std::string policy;
  double recorded_seconds = 0, replayed_seconds = 0;
  /// MeasuredRun::lost_to_other_processes (negative: unknown): above
  /// kReplayDisturbedTolerance the recorded times are not the code's alone.
  double lost_to_other_processes = -1;
  double error() const;  // (replayed - recorded) / recorded
  bool within_tolerance() const;
  nlohmann::ordered_json json() const;
  std::string warning() const;  // "" when within tolerance and not disturbed
};

/// What replay reads and assumes, before any policy is replayed.
struct ReplaySetup {
  std::filesystem::path input;
  std::string policy;    // as asked: a name or "all"
  MeasuredRun run;       // with the options applied
  MeasuredRun recorded;  // as read (the check's settings)
  NetworkModel network;
  std::string network_note;             // which network, and what was fitted
  std::vector<const Policy*> policies;  // traditional first: the speed-ups' baseline
};

/// Reads `input` and resolves `options` against it. Throws
/// std::invalid_argument (MeasuredRunError for the file) naming the option
/// or field.
ReplaySetup replay_setup(const std::filesystem::path& input, const ReplayOptions& options);

struct ReplayResult {
  ReplaySetup setup;
  nlohmann::ordered_json assumptions;  // what every prediction rests on
  /// One summary per policy (prediction_summary, speedup_over_traditional,
  /// "assumptions", and "recorded_check" when `check` is set): every
  /// policy for "all", else traditional (the baseline) only if asked for.
  std::vector<nlohmann::ordered_json> predictions;
  std::optional<ReplayCheck> check;  // for a trace or a run.json of a plan that ran
};

/// Observers of one policy's simulated run (a TraceRecorder for --trace-out), or none.
using ReplayObserversFn = std::function<std::vector<Observer*>(const Policy&)>;

/// Replays every policy of `setup`. Throws BudgetError (a budget the plans
/// cannot fit), std::invalid_argument, or PlanError.
ReplayResult replay(const ReplaySetup& setup, const ReplayObserversFn& observers = {});
inline ReplayResult replay(const std::filesystem::path& input, const ReplayOptions& options) {
  return replay(replay_setup(input, options));
}

/// The assumptions of `setup` as JSON: ranks, threads, cores_per_rank,
/// budget_bytes (null: unlimited), compositor (algorithm, radix_k),
/// collective_core_share, network (name, note and all six rates).
nlohmann::ordered_json replay_assumptions(const ReplaySetup& setup);

/// The same as lines of text for the table's header.
std::string replay_assumptions_text(const nlohmann::ordered_json& assumptions);

/// `--network NAME or FILE`: a preset, or a JSON file of network_from_json's
/// fields, every rate stated and no other key. Throws std::invalid_argument
/// naming the file and the key.
NetworkModel network_from_spec(const std::string& spec);

}  // namespace cinesched
