// `cinesched replay`: a recorded run's costs through other policies' plans,
// in virtual time (runtime/simulator.hpp), with no rendering and no MPI
// traffic: what those policies would have taken.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>

#include "composite/compositor.hpp"
#include "policies/policy.hpp"
#include "policies/prediction.hpp"
#include "runtime/error.hpp"
#include "runtime/simulator.hpp"
#include "runtime/trace.hpp"
#include "study/replay.hpp"
#include "tasks/image_cost_model.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/task_kinds.hpp"
#include "tools/commands.hpp"
#include "tools/speedup_table.hpp"

namespace cinesched {
namespace {

struct ReplayState {
  std::string input;
  ReplayOptions options;
  int ranks = 0;
  std::string budget;
  int threads = 0;
  double cores = -1;
  bool json = false;
  std::string trace_out;
  std::string render_profile;
};

// A trace file of ours may be replaced; anything else at that path stays.
std::string trace_out_problem(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) return "'" + path.string() + "' is a directory; name a file";
  if (fs::exists(path, ec)) {
    std::ifstream in(path);
    char head[14] = {};
    in.read(head, 13);
    if (std::string(head) != "{\"cinesched\":") {
      return "'" + path.string() + "' exists and is not a trace written by cinesched";
    }
  }
  return {};
}

// Where --trace-out puts `policy`'s simulated run, or "" for none.
std::string trace_path(const ReplayState& state, const Policy& policy) {
  if (state.trace_out.empty()) return {};
  if (state.options.policy == "all") {
    return state.trace_out + "." + std::string(policy.name) + ".json";
  }
  return policy.name == state.options.policy ? state.trace_out : std::string();
}

// The options as typed, checked against the input: exit code 2 material.
ReplaySetup setup_of(ReplayState& state) {
  ReplayOptions& o = state.options;
  if (state.ranks > 0) o.ranks = state.ranks;
  if (!state.budget.empty()) o.budget_bytes = parse_bytes(state.budget);
  if (state.threads > 0) o.threads = state.threads;
  if (state.cores >= 0) o.cores_per_rank = state.cores;
  ReplaySetup setup = replay_setup(state.input, o);
  for (const Policy* p : setup.policies) {
    const std::string path = trace_path(state, *p);
    if (std::string why = path.empty() ? "" : trace_out_problem(path); !why.empty()) {
      throw std::invalid_argument("--trace-out: " + why);
    }
  }
  return setup;
}

void print_text(const ReplayResult& r, std::ostream& out) {
  const MeasuredRun& run = r.setup.run;
  out << "replaying " << run.source << " " << r.setup.input.string() << " on " << run.ranks
      << " ranks, " << run.threads << " thread" << (run.threads == 1 ? "" : "s") << " per rank"
      << (run.cores_per_rank > 0 ? fmt::format(" sharing {:g} core{}", run.cores_per_rank,
                                               run.cores_per_rank == 1 ? "" : "s")
                                 : std::string())
      << "; network: " << r.setup.network_note << "\n"
      << replay_assumptions_text(r.assumptions);
  if (r.check) {
    out << fmt::format("check: {} recorded {:.4g} s, replayed {:.4g} s ({:+.1f} %)\n",
                       r.check->policy, r.check->recorded_seconds, r.check->replayed_seconds,
                       r.check->error() * 100);
  }
  out << "\n" << speedup_table(r.predictions);
}

// Writes the simulated runs --trace-out asked for, each with its summary.
void write_traces(const ReplayState& state, const ReplayResult& result,
                  std::map<std::string, TraceRecorder>& traces) {
  for (const nlohmann::ordered_json& s : result.predictions) {
    const std::string name = s["policy"].get<std::string>();
    if (traces.contains(name)) {
      traces[name].write_chrome_trace(trace_path(state, find_policy(name)),
                                      nlohmann::json(s).dump());
    }
  }
}

// Rank 0's whole replay; returns the exit code.
int run_replay(ReplayState& state) {
  ReplaySetup setup;
  try {
    setup = setup_of(state);
  } catch (const std::invalid_argument& e) {
    std::cerr << "cinesched replay: " << e.what() << '\n';
    return kUsageError;
  }
  std::map<std::string, TraceRecorder> traces;
  ReplayResult result;
  try {
    result = replay(setup, [&](const Policy& p) {
      return trace_path(state, p).empty() ? std::vector<Observer*>{}
                                          : std::vector<Observer*>{&traces[std::string(p.name)]};
    });
    write_traces(state, result, traces);
  } catch (const BudgetError& e) {
    std::cerr << "cinesched replay: --budget: " << e.what() << '\n';
    return kUsageError;
  } catch (const std::invalid_argument& e) {
    std::cerr << "cinesched replay: " << e.what() << '\n';
    return kUsageError;
  } catch (const std::exception& e) {  // PlanError, a file that cannot be written
    std::cerr << "cinesched replay: " << error_text(e) << '\n';
    return kRunFailed;
  }
  if (!state.render_profile.empty()) {
    try {
      std::ofstream out(state.render_profile);
      out << render_profile_csv(setup.run);
      if (!out.flush()) throw std::runtime_error("cannot write '" + state.render_profile + "'");
    } catch (const std::exception& e) {
      std::cerr << "cinesched replay: --render-profile: " << e.what() << '\n';
      return kUsageError;
    }
  }
  if (result.check && !result.check->warning().empty()) {
    std::cerr << "cinesched replay: warning: " << result.check->warning() << '\n';
  }
  if (state.json) {
    std::cout << nlohmann::ordered_json(result.predictions).dump(2) << '\n';
  } else {
    print_text(result, std::cout);
  }
  return 0;
}

}  // namespace

CommandRunner add_replay_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "replay",
      "predict other policies from a recorded run: its plans run in virtual time on the costs "
      "a trace, a run.json or a synth-trace file holds");
  auto state = std::make_shared<ReplayState>();
  cmd->add_option("input", state->input,
                  "TRACE_OR_RUNJSON: a `render --trace` file, a run.json or a synth-trace file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--policy", state->options.policy, policy_names() + ", or all")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            if (v == "all") return {};
            try {
              find_policy(v);
            } catch (const std::invalid_argument& e) {
              return std::string(e.what()) + ", or all";
            }
            return {};
          },
          "POLICY"));
  cmd->add_option("--ranks", state->ranks,
                  "rank count to predict (default: the recorded one; a synth-trace file may hold "
                  "several)")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--budget", state->budget,
                  "memory budget per rank (256MiB, 1GiB, unlimited; default: the recorded one)")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            try {
              parse_bytes(v);
            } catch (const std::invalid_argument& e) {
              return e.what();
            }
            return {};
          },
          "BYTES"));
  cmd->add_option("--threads", state->threads,
                  "worker threads per rank, 1..1024 (default: the recorded run's)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--cores-per-rank", state->cores,
                  "cores a rank's threads share, 0 = a core each (default: the recorded run's; "
                  "1 for a synth-trace file)")
      ->check(CLI::Range(0.0, 1024.0));
  cmd->add_option("--network", state->options.network,
                  "compositing network: " + network_preset_names() + ", or a JSON file of {" +
                      network_fields() +
                      "}: every rate stated, a number > 0 (name optional; a missing rate or any "
                      "other key is refused) (default: shared-memory with its rates fitted to "
                      "the run's measured composites; " +
                      std::string(kPaperMachineNetwork) + " for a synth-trace file)");
  cmd->add_option("--compositor", state->options.compositor,
                  "compositing schedule: direct-send | binary-swap | radix-k (default: the "
                  "recorded run's, or the one `synth-trace --compositor` recorded; direct-send "
                  "for a synth-trace file that records none; the paper and the study use "
                  "radix-k)")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            try {
              parse_compositor(v);
            } catch (const std::invalid_argument& e) {
              return e.what();
            }
            return {};
          },
          "COMPOSITOR"));
  cmd->add_flag("--json", state->json,
                "print a JSON array, one object per policy, instead of the table");
  cmd->add_option("--trace-out", state->trace_out,
                  "write the simulated run as a Chrome trace (Perfetto); with --policy all, "
                  "FILE.<policy>.json per policy");
  cmd->add_option("--render-profile", state->render_profile,
                  "write the paper's Figure 3 for these costs as CSV: per image, the slowest "
                  "rank's render (what A1 waits for) and the render of the rank slowest over all "
                  "images (what bounds A2-A4)");

  return [state](const Comm& comm) {
    // Replay is serial: rank 0 alone reads the files and computes, and every
    // rank ends with its exit code, so that ranks that see the files
    // differently cannot disagree.
    const int code = comm.rank() == 0 ? run_replay(*state) : 0;
    return std::stoi(broadcast_string(comm, std::to_string(code)));
  };
}

}  // namespace cinesched
