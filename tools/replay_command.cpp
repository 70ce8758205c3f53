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
#include "tasks/output_paths.hpp"
#include "tasks/task_kinds.hpp"
#include "tools/commands.hpp"
#include "tools/job_options.hpp"
#include "tools/speedup_table.hpp"

namespace cinesched {
namespace {

// The flags as typed.
struct ReplayFlags {
  std::string input;
  ReplayOptions options;  // with the overrides below still unset
  int ranks = 0;
  std::string budget;
  int threads = 0;
  double cores = -1;
  bool json = false;
  std::string trace_out;
  std::string render_profile;
};

void add_replay_flags(CLI::App& cmd, ReplayFlags& flags) {
  cmd.add_option("input", flags.input,
                 "TRACE_OR_RUNJSON: a `render --trace` file, a run.json or a synth-trace file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd.add_option("--policy", flags.options.policy, policy_names() + ", or all")
      ->capture_default_str()
      ->check(policy_validator(true));
  cmd.add_option("--ranks", flags.ranks,
                 "rank count to predict (default: the recorded one; a synth-trace file may hold "
                 "several)")
      ->check(CLI::Range(1, 1 << 20));
  cmd.add_option("--budget", flags.budget,
                 "memory budget per rank (256MiB, 1GiB, unlimited; default: the recorded one)")
      ->check(from_parser("BYTES", [](const std::string& v) { parse_bytes(v); }));
  cmd.add_option("--threads", flags.threads,
                 "worker threads per rank, 1..1024 (default: the recorded run's)")
      ->check(CLI::Range(1, 1024));
  cmd.add_option("--cores-per-rank", flags.cores,
                 "cores a rank's threads share, 0 = a core each (default: the recorded run's; "
                 "1 for a synth-trace file)")
      ->check(CLI::Range(0.0, 1024.0));
  cmd.add_option("--network", flags.options.network,
                 "compositing network: " + network_preset_names() + ", or a JSON file of {" +
                     network_fields() +
                     "}: every rate stated, a number > 0 (name optional; a missing rate or any "
                     "other key is refused) (default: shared-memory with its rates fitted to "
                     "the run's measured composites; " +
                     std::string(kPaperMachineNetwork) + " for a synth-trace file)");
  cmd.add_option("--compositor", flags.options.compositor,
                 "compositing schedule: direct-send | binary-swap | radix-k (default: the "
                 "recorded run's, or the one `synth-trace --compositor` recorded; direct-send "
                 "for a synth-trace file that records none; the paper and the study use "
                 "radix-k)")
      ->check(from_parser("COMPOSITOR", [](const std::string& v) { parse_compositor(v); }));
  cmd.add_flag("--json", flags.json,
               "print a JSON array, one object per policy, instead of the table");
  cmd.add_option("--trace-out", flags.trace_out,
                 "write the simulated run as a Chrome trace (Perfetto); with --policy all, "
                 "FILE.<policy>.json per policy");
  cmd.add_option("--render-profile", flags.render_profile,
                 "write the paper's Figure 3 for these costs as CSV: per image, the slowest "
                 "rank's render (what A1 waits for) and the render of the rank slowest over all "
                 "images (what bounds A2-A4)");
}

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
  // Writable, or its directory can be made (the writer makes it). This
  // process alone: replay runs on rank 0 only.
  return writable_file_problem(Comm(MPI_COMM_SELF), path);
}

// Where --trace-out puts `policy`'s simulated run, or "" for none.
std::string trace_path(const ReplayFlags& flags, const Policy& policy) {
  if (flags.trace_out.empty()) return {};
  if (flags.options.policy == "all") {
    return flags.trace_out + "." + std::string(policy.name) + ".json";
  }
  return policy.name == flags.options.policy ? flags.trace_out : std::string();
}

// The replay options: the flags' overrides of the recorded run's.
ReplayOptions replay_options(const ReplayFlags& flags) {
  ReplayOptions o = flags.options;
  if (flags.ranks > 0) o.ranks = flags.ranks;
  if (!flags.budget.empty()) o.budget_bytes = parse_bytes(flags.budget);
  if (flags.threads > 0) o.threads = flags.threads;
  if (flags.cores >= 0) o.cores_per_rank = flags.cores;
  return o;
}

// The options as typed, checked against the input: exit code 2 material.
ReplaySetup setup_of(const ReplayFlags& flags) {
  ReplaySetup setup = replay_setup(flags.input, replay_options(flags));
  for (const Policy* p : setup.policies) {
    const std::string path = trace_path(flags, *p);
    if (std::string why = path.empty() ? "" : trace_out_problem(path); !why.empty()) {
      throw std::invalid_argument("--trace-out: " + why);
    }
  }
  return setup;
}

// Writes the simulated runs --trace-out asked for, each with its summary.
void write_traces(const ReplayFlags& flags, const ReplayResult& result,
                  std::map<std::string, TraceRecorder>& traces) {
  for (const nlohmann::ordered_json& s : result.predictions) {
    const std::string name = s["policy"].get<std::string>();
    if (traces.contains(name)) {
      traces[name].write_chrome_trace(trace_path(flags, find_policy(name)),
                                      nlohmann::json(s).dump());
    }
  }
}

// Each step below returns 0 to go on or the exit code, having said why.

int checked_setup(const ReplayFlags& flags, ReplaySetup& setup) {
  try {
    setup = setup_of(flags);
  } catch (const std::invalid_argument& e) {
    std::cerr << "cinesched replay: " << e.what() << '\n';
    return kUsageError;
  }
  return 0;
}

// Every policy's plan simulated on the setup's costs, and the traces
// --trace-out asked for written.
int replayed(const ReplayFlags& flags, const ReplaySetup& setup, ReplayResult& result) {
  std::map<std::string, TraceRecorder> traces;
  try {
    result = replay(setup, [&](const Policy& p) {
      return trace_path(flags, p).empty() ? std::vector<Observer*>{}
                                          : std::vector<Observer*>{&traces[std::string(p.name)]};
    });
    write_traces(flags, result, traces);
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
  return 0;
}

// The paper's Figure 3 of the costs, if --render-profile asked for it.
int write_render_profile(const ReplayFlags& flags, const MeasuredRun& run) {
  if (flags.render_profile.empty()) return 0;
  try {
    std::ofstream out(flags.render_profile);
    out << render_profile_csv(run);
    if (!out.flush()) throw std::runtime_error("cannot write '" + flags.render_profile + "'");
  } catch (const std::exception& e) {
    std::cerr << "cinesched replay: --render-profile: " << e.what() << '\n';
    return kUsageError;
  }
  return 0;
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

// The check's warning, then the predictions as the table or as JSON.
void print_result(const ReplayFlags& flags, const ReplayResult& result) {
  if (result.check && !result.check->warning().empty()) {
    std::cerr << "cinesched replay: warning: " << result.check->warning() << '\n';
  }
  if (flags.json) {
    std::cout << nlohmann::ordered_json(result.predictions).dump(2) << '\n';
  } else {
    print_text(result, std::cout);
  }
}

// Rank 0's whole replay; returns the exit code.
int run_replay(const ReplayFlags& flags) {
  ReplaySetup setup;
  if (int code = checked_setup(flags, setup); code != 0) return code;
  ReplayResult result;
  if (int code = replayed(flags, setup, result); code != 0) return code;
  if (int code = write_render_profile(flags, setup.run); code != 0) return code;
  print_result(flags, result);
  return 0;
}

}  // namespace

CommandRunner add_replay_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "replay",
      "predict other policies from a recorded run: its plans run in virtual time on the costs "
      "a trace, a run.json or a synth-trace file holds");
  auto flags = std::make_shared<ReplayFlags>();
  add_replay_flags(*cmd, *flags);
  return [flags](const Comm& comm) {
    // Replay is serial: rank 0 alone reads the files and computes, and every
    // rank ends with its exit code, so that ranks that see the files
    // differently cannot disagree.
    const int code = comm.rank() == 0 ? run_replay(*flags) : 0;
    return std::stoi(broadcast_string(comm, std::to_string(code)));
  };
}

}  // namespace cinesched
