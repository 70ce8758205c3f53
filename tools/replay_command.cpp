// `cinesched replay`: a recorded run's costs through other policies' plans,
// in virtual time (runtime/simulator.hpp), with no rendering and no MPI
// traffic: what those policies would have taken.
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "policies/policy.hpp"
#include "policies/prediction.hpp"
#include "runtime/simulator.hpp"
#include "runtime/trace.hpp"
#include "tasks/image_cost_model.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/task_kinds.hpp"
#include "tools/commands.hpp"
#include "tools/speedup_table.hpp"

namespace cinesched {
namespace {

struct ReplayState {
  std::string input;
  std::string policy = "all";
  int ranks = 0;
  std::string budget;
  int threads = 0;
  double cores = -1;
  std::string network;
  bool json = false;
  std::string trace_out;
  std::string render_profile;
};

// --network NAME or FILE; "" = this machine's model fitted to the run.
NetworkModel chosen_network(const std::string& spec) {
  if (std::filesystem::exists(spec)) {
    std::ifstream in(spec);
    try {
      return network_from_json(nlohmann::json::parse(in));
    } catch (const std::exception& e) {
      throw std::invalid_argument("--network: '" + spec + "': " + e.what());
    }
  }
  try {
    return network_preset(spec);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--network: ") + e.what());
  }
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
  return {};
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
  cmd->add_option("--policy", state->policy, policy_names() + ", or all")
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
  cmd->add_option("--network", state->network,
                  "compositing network: " + network_preset_names() +
                      ", or a JSON file {latency_seconds, message_seconds, "
                      "bandwidth_bytes_per_second, composite_bytes_per_second} (default: "
                      "shared-memory with its rates fitted to the run's measured composites; " +
                      std::string(kPaperMachineNetwork) + " for a synth-trace file)");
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
    // Replay is serial; every rank computes the same and rank 0 speaks.
    const bool speak = comm.rank() == 0;
    MeasuredRun run;
    NetworkModel network;
    std::vector<const Policy*> chosen;
    std::string network_note;
    try {
      run = read_measured_run(state->input,
                              state->ranks > 0 ? std::optional<int>(state->ranks) : std::nullopt);
      if (!state->budget.empty()) run.job.budget_bytes = parse_bytes(state->budget);
      if (state->threads > 0) run.threads = state->threads;
      if (state->cores >= 0) run.cores_per_rank = state->cores;
      if (!state->network.empty()) {
        network = chosen_network(state->network);
        network_note = network.name;
      } else {
        network = default_network(run, &network_note);
      }
      if (state->policy == "all") {
        for (const Policy& p : policies()) chosen.push_back(&p);
      } else {
        chosen.push_back(&find_policy("traditional"));  // the baseline of the speed-up
        if (state->policy != "traditional") chosen.push_back(&find_policy(state->policy));
      }
      if (!state->trace_out.empty()) {
        for (const Policy* p : chosen) {
          if (state->policy != "all" && p->name != state->policy) continue;
          const std::string path = state->policy == "all"
                                       ? state->trace_out + "." + std::string(p->name) + ".json"
                                       : state->trace_out;
          if (std::string why = trace_out_problem(path); !why.empty()) {
            throw std::invalid_argument("--trace-out: " + why);
          }
        }
      }
    } catch (const std::invalid_argument& e) {
      if (speak) std::cerr << "cinesched replay: " << e.what() << '\n';
      return kUsageError;
    }

    // adaptive chooses on the replayed costs, as with --costs.
    const ImageCostModel costs(run, network);
    std::vector<nlohmann::ordered_json> results;
    try {
      for (const Policy* p : chosen) {
        TraceRecorder trace;
        const bool traced =
            !state->trace_out.empty() && (state->policy == "all" || p->name == state->policy);
        std::vector<Observer*> observers;
        if (traced) observers.push_back(&trace);
        results.push_back(prediction_summary(*p, run, predict(*p, run, costs, observers), network));
        if (traced && speak) {
          trace.write_chrome_trace(state->policy == "all"
                                       ? state->trace_out + "." + std::string(p->name) + ".json"
                                       : state->trace_out,
                                   results.back().dump());
        }
      }
    } catch (const BudgetError& e) {
      if (speak) std::cerr << "cinesched replay: --budget: " << e.what() << '\n';
      return kUsageError;
    } catch (const std::invalid_argument& e) {
      if (speak) std::cerr << "cinesched replay: " << e.what() << '\n';
      return kUsageError;
    } catch (const std::exception& e) {  // PlanError, a file that cannot be written
      if (speak) std::cerr << "cinesched replay: " << e.what() << '\n';
      return kRunFailed;
    }
    add_speedups(results);
    if (state->policy != "all" && state->policy != "traditional") results.erase(results.begin());
    if (!speak) return 0;
    if (!state->render_profile.empty()) {
      try {
        std::ofstream out(state->render_profile);
        out << render_profile_csv(run);
        if (!out.flush()) throw std::runtime_error("cannot write '" + state->render_profile + "'");
      } catch (const std::exception& e) {
        std::cerr << "cinesched replay: --render-profile: " << e.what() << '\n';
        return kUsageError;
      }
    }
    if (state->json) {
      std::cout << nlohmann::ordered_json(results).dump(2) << '\n';
    } else {
      std::cout << "replaying " << run.source << " " << state->input << " on " << run.ranks
                << " ranks, " << run.threads << " thread" << (run.threads == 1 ? "" : "s")
                << " per rank"
                << (run.cores_per_rank > 0 ? fmt::format(" sharing {:g} core{}", run.cores_per_rank,
                                                         run.cores_per_rank == 1 ? "" : "s")
                                           : std::string())
                << "; network: " << network_note << "\n\n"
                << speedup_table(results);
    }
    return 0;
  };
}

}  // namespace cinesched
