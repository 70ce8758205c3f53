#include "study/replay.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "composite/compositor.hpp"
#include "policies/in_parallel.hpp"
#include "policies/plan_size.hpp"
#include "policies/policy.hpp"
#include "policies/prediction.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/node_memory.hpp"
#include "runtime/simulator.hpp"
#include "tasks/input_file.hpp"

namespace cinesched {
namespace {

std::vector<const Policy*> chosen_policies(const std::string& policy) {
  std::vector<const Policy*> chosen;
  if (policy == "all") {
    for (const Policy& p : policies()) chosen.push_back(&p);
    return chosen;
  }
  const Policy& asked = find_policy(policy);  // throws naming the allowed names
  chosen.push_back(&find_policy("traditional"));
  if (asked.name != "traditional") chosen.push_back(&asked);
  return chosen;
}

nlohmann::ordered_json network_json(const NetworkModel& n, const std::string& note) {
  return {{"name", n.name},
          {"note", note},
          {"latency_seconds", n.latency_seconds},
          {"message_seconds", n.message_seconds},
          {"bandwidth_bytes_per_second", n.bandwidth_bytes_per_second},
          {"node_bandwidth_bytes_per_second", n.node_bandwidth_bytes_per_second > 0
                                                  ? n.node_bandwidth_bytes_per_second
                                                  : n.bandwidth_bytes_per_second},
          {"composite_bytes_per_second", n.composite_bytes_per_second},
          {"scan_pixels_per_second", n.scan_pixels_per_second}};
}

// How the recorded run's composites moved pixels and how the predictions'
// do, with why.
nlohmann::ordered_json transport_json(const ReplaySetup& s) {
  const MeasuredRun& recorded = s.recorded;
  const bool in_place = s.run.job.compositor.transport == CompositeTransport::shared;
  std::string note;
  if (in_place) {
    note =
        "in place through node-shared memory, as recorded: every rank reads every rank's "
        "drawn bands in its share of the batch's pixels and writes the output, at the scan "
        "rate fitted to the recorded composites; no bytes sent; an allgather and a barrier "
        "per composite";
  } else if (recorded.composite_transport == "shared") {
    note = "as messages over " + s.network.name +
           " at its stated rates: the recorded run composited in place on one node (no byte "
           "sent), so none of its composite times informs these rates";
  } else if (recorded.composite_transport.empty()) {
    note = "as messages over " + s.network.name + ": the input measured no composite";
  } else {
    note = "as messages, as recorded";
  }
  // Where "recorded" came from: the run's own record of what its
  // composites took, or (files written before it) what the run asked for,
  // with auto inferred from the bytes sent.
  const std::string& basis = recorded.composite_transport_basis;
  if (basis == "recorded") {
    const std::string used = recorded.recorded_composite_transport_used;
    if (const auto& c = recorded.composite_calls) {
      note += fmt::format(
          "; the recorded run's composites took {} ({} C/MC calls in place, {} as messages; {} "
          "gathers in place, {} as messages: composite_transport_used)",
          used, c->composites_in_place, c->composites_as_messages, c->gathers_in_place,
          c->gathers_as_messages);
    } else {
      note += "; the recorded run's composites took " + used + " (composite_transport_used)";
    }
    if (used == "mixed") note += ", modelled as most of its composite calls ran";
  } else if (basis == "inferred") {
    note +=
        "; the recorded run does not say what its composites took (no composite_transport_used): "
        "inferred from its auto transport, no byte sent under an unlimited budget being in place";
  } else if (basis == "asked") {
    note += "; the recorded run asked for " + recorded.requested_composite_transport +
            ", which never falls back (no composite_transport_used)";
  } else if (basis == "assumed") {
    note += "; the recorded run names no transport: messages assumed";
  }
  auto or_null = [](const std::string& v) {
    return v.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(v);
  };
  return {{"modelled", std::string(to_string(s.run.job.compositor.transport))},
          {"recorded", or_null(recorded.composite_transport)},
          {"requested", or_null(recorded.requested_composite_transport)},
          {"used", or_null(recorded.recorded_composite_transport_used)},
          {"basis", or_null(basis)},
          {"note", note}};
}

// The recorded policy on the recorded settings, when the input is a run of
// a plan that can be rebuilt.
std::optional<ReplayCheck> check_recorded(const ReplaySetup& s) {
  const MeasuredRun& run = s.recorded;
  if (run.source == "synth-trace" || run.policy.empty() || run.recorded_total_seconds <= 0) {
    return std::nullopt;
  }
  const Policy* policy = nullptr;
  for (const Policy& p : policies()) {
    if (p.name == run.policy && !p.learns) policy = &p;
  }
  if (!policy) return std::nullopt;
  // On the predictions' transport: with a named network the recorded
  // run's in-place composites are modelled as that network's messages too.
  MeasuredRun modelled = run;
  modelled.job.compositor.transport = s.run.job.compositor.transport;
  const ImageCostModel costs(modelled, s.network);
  return ReplayCheck{.policy = run.policy,
                     .recorded_seconds = run.recorded_total_seconds,
                     .replayed_seconds = predict(*policy, modelled, costs).result.seconds,
                     .lost_to_other_processes = run.lost_to_other_processes};
}

}  // namespace

double ReplayCheck::error() const {
  return recorded_seconds > 0 ? (replayed_seconds - recorded_seconds) / recorded_seconds : 0;
}

bool ReplayCheck::within_tolerance() const { return std::abs(error()) <= kReplayCheckTolerance; }

nlohmann::ordered_json ReplayCheck::json() const {
  return {{"policy", policy},
          {"recorded_seconds", recorded_seconds},
          {"replayed_seconds", replayed_seconds},
          {"error", error()},
          {"tolerance", kReplayCheckTolerance},
          {"within_tolerance", within_tolerance()},
          {"lost_to_other_processes", lost_to_other_processes >= 0
                                          ? nlohmann::ordered_json(lost_to_other_processes)
                                          : nlohmann::ordered_json(nullptr)}};
}

std::string ReplayCheck::warning() const {
  std::string busy;
  if (lost_to_other_processes > kReplayDisturbedTolerance) {
    busy = fmt::format(
        "the recorded run lost {:.0f} % of its time to other processes on its machine (its "
        "renders waited for a core beyond what its own threads took): its costs are not the "
        "code's alone, record it on a quiet machine",
        lost_to_other_processes * 100);
  }
  if (within_tolerance()) return busy;
  return (busy.empty() ? "" : busy + "; ") +
         fmt::format(
             "the recorded run ({}) took {:.4g} s and its replay {:.4g} s ({:+.0f} %, more than "
             "{:.0f} %): the model does not describe this run (a busy machine while it was "
             "recorded? "
             "another machine's --network?), and every prediction below carries that error",
             policy, recorded_seconds, replayed_seconds, error() * 100,
             kReplayCheckTolerance * 100);
}

NetworkModel network_from_spec(const std::string& spec) {
  std::error_code ec;
  if (std::filesystem::exists(spec, ec)) {
    try {
      return network_from_json(parse_json_input(read_input_file(spec, kMaxConfigFileBytes), spec));
    } catch (const InputFileError& e) {  // it names the file
      throw std::invalid_argument(std::string("--network: ") + e.what());
    } catch (const std::exception& e) {
      const std::string what = e.what();  // "network: ...", named once here
      throw std::invalid_argument("--network: '" + spec +
                                  "': " + (what.starts_with("network: ") ? what.substr(9) : what));
    }
  }
  try {
    return network_preset(spec);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--network: ") + e.what());
  }
}

ReplaySetup replay_setup(const std::filesystem::path& input, const ReplayOptions& o) {
  ReplaySetup s;
  s.input = input;
  s.policy = o.policy;
  s.run = read_measured_run(input, o.ranks);
  s.recorded = s.run;
  if (o.budget_bytes) s.run.job.budget_bytes = *o.budget_bytes;
  if (o.threads) s.run.threads = *o.threads;
  if (o.cores_per_rank) s.run.cores_per_rank = *o.cores_per_rank;
  if (!o.compositor.empty()) {
    try {
      s.run.job.compositor.algorithm = parse_compositor(o.compositor);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("--compositor: ") + e.what());
    }
  }
  // Composites in place only on the node the run was recorded on, at the
  // rates fitted to it: a named network is a machine whose composites go as
  // messages at that network's rates, which no in-place composite informs;
  // a synth-trace file measured no composite.
  if (!o.network.empty() || s.run.job.compositor.transport != CompositeTransport::shared) {
    s.run.job.compositor.transport = CompositeTransport::messages;
  }
  if (!o.network.empty()) {
    s.network = network_from_spec(o.network);
    s.network_note = s.network.name;
  } else {
    s.network = default_network(s.run, &s.network_note);
  }
  try {
    s.policies = chosen_policies(o.policy);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--policy: ") + e.what() + ", or all");
  }
  // Rank 0 alone replays, holding the plans of every policy at once.
  for (const Policy* p : s.policies) {
    const std::uint64_t memory = node_memory_bytes() / s.policies.size();
    if (std::string why = plan_size_problem(*p, s.run.job.plan_request(s.run.ranks), memory);
        !why.empty())
      throw std::invalid_argument("--ranks: " + why);
  }
  return s;
}

namespace {

// What a prediction's writes cost, and what that cost leaves out: the
// simulator's cores are per rank, so a write costs the same whatever the
// other ranks of its node write meanwhile, and an A1 trace (rank 0 writes
// alone) never measures two at once.
nlohmann::ordered_json writes_json(const MeasuredRun& run) {
  nlohmann::ordered_json w;
  w["seconds_per_image"] = run.write_seconds_per_image;
  const bool exr = run.job.type == ImageType::explorable;
  w["format"] = exr ? "exr" : "png";
  if (run.write_seconds_per_image <= 0) {
    w["note"] =
        "the input measured no write (a synth-trace file, or a run that wrote no "
        "image): predictions write nothing";
  } else {
    w["note"] = fmt::format(
        "each image costs the recorded run's write time per image (its writes' wall time less "
        "what ran beside them on their rank), whatever the other ranks of its node write at the "
        "same time; a policy that writes on every rank at once (no-gather, pipelined) is "
        "predicted as if each wrote alone, which for {} measured {} too little on the project's "
        "2-core VM (docs/PERFORMANCE.md)",
        exr ? "OpenEXR" : "PNG", exr ? "1.2-1.75x" : "1.05-1.10x");
  }
  return w;
}

}  // namespace

nlohmann::ordered_json replay_assumptions(const ReplaySetup& s) {
  const MeasuredRun& run = s.run;
  nlohmann::ordered_json a;
  a["format"] = kReplayFormat;
  a["input"] = s.input.string();
  a["source"] = run.source;
  a["ranks"] = run.ranks;
  a["threads_per_rank"] = run.threads;
  a["cores_per_rank"] = run.cores_per_rank;  // 0: a core per thread
  a["budget_bytes"] = run.job.budget_bytes == kUnlimitedBytes
                          ? nlohmann::ordered_json(nullptr)
                          : nlohmann::ordered_json(run.job.budget_bytes);
  a["budget"] = run.job.budget_bytes == kUnlimitedBytes ? std::string("unlimited")
                                                        : format_bytes(run.job.budget_bytes);
  a["compositor"] = {{"algorithm", std::string(to_string(run.job.compositor.algorithm))},
                     {"radix_k", run.job.compositor.radix_k}};
  // Each share: the value used, where it came from, and what the run measured (null: none).
  auto share = [&](const std::string& key, double used, std::string source, double measured,
                   int samples) {
    a[key] = used;
    a[key + "_source"] = std::move(source);
    a["measured_" + key] =
        samples > 0 ? nlohmann::ordered_json(measured) : nlohmann::ordered_json(nullptr);
  };
  share("collective_core_share", run.collective_core_share, run.collective_core_share_source(),
        run.measured_collective_core_share, run.measured_collective_core_share_samples);
  share("collective_wait_share", run.collective_wait_share, run.collective_wait_share_source(),
        run.measured_collective_wait_share, run.measured_collective_wait_share_samples);
  a["network"] = network_json(s.network, s.network_note);
  a["composite_transport"] = transport_json(s);
  a["writes"] = writes_json(run);
  return a;
}

namespace {

std::string writes_text(const nlohmann::ordered_json& a) {
  if (!a.contains("writes")) return {};
  const auto& w = a["writes"];
  return fmt::format("writes {} at {:.3g} ms per image: {}\n", w["format"].get<std::string>(),
                     w["seconds_per_image"].get<double>() * 1e3, w["note"].get<std::string>());
}

std::string transport_text(const nlohmann::ordered_json& a) {
  if (!a.contains("composite_transport")) return {};
  const auto& t = a["composite_transport"];
  const auto name = [](const nlohmann::ordered_json& v) {
    return v.is_string() ? v.get<std::string>() : std::string("none");
  };
  return fmt::format("composites {} (recorded: {}, asked: {}): {}\n",
                     t["modelled"].get<std::string>() == "shared" ? "in place" : "as messages",
                     name(t["recorded"]), name(t["requested"]), t["note"].get<std::string>());
}

}  // namespace

std::string replay_assumptions_text(const nlohmann::ordered_json& a) {
  const auto& n = a["network"];
  const double cores = a["cores_per_rank"].get<double>();
  const int threads = a["threads_per_rank"].get<int>();
  std::string radix;
  if (!a["compositor"]["radix_k"].empty()) radix = " " + a["compositor"]["radix_k"].dump();
  return fmt::format(
             "assumes: {} ranks, {} thread{} per rank {}, budget {}, compositor {}{}, a running "
             "collective takes {:.3g} of a core ({}), one waiting for its last rank {:.3g} ({})\n"
             "network {}: latency {:.3g} us per round, {:.3g} us per message, bandwidth "
             "{:.3g} GB/s per rank ({:.3g} GB/s alone on its node), compositing {:.3g} GB/s, "
             "scanning {:.3g} Gpixel/s\n",
             a["ranks"].get<int>(), threads, threads == 1 ? "" : "s",
             cores > 0 ? fmt::format("sharing {:g} core{}", cores, cores == 1 ? "" : "s")
                       : std::string("on a core each"),
             a["budget"].get<std::string>(), a["compositor"]["algorithm"].get<std::string>(), radix,
             a["collective_core_share"].get<double>(),
             a.value("collective_core_share_source", std::string("assumed")),
             a.value("collective_wait_share", 0.0),
             a.value("collective_wait_share_source", std::string("assumed")),
             n["name"].get<std::string>(), n["latency_seconds"].get<double>() * 1e6,
             n["message_seconds"].get<double>() * 1e6,
             n["bandwidth_bytes_per_second"].get<double>() * 1e-9,
             n["node_bandwidth_bytes_per_second"].get<double>() * 1e-9,
             n["composite_bytes_per_second"].get<double>() * 1e-9,
             n["scan_pixels_per_second"].get<double>() * 1e-9) +
         transport_text(a) + writes_text(a);
}

ReplayResult replay(const ReplaySetup& setup, const ReplayObserversFn& observers) {
  ReplayResult r{.setup = setup, .assumptions = replay_assumptions(setup)};
  // adaptive chooses on the replayed costs, as with --costs.
  const ImageCostModel costs(setup.run, setup.network);
  // The plans that do not learn, made first so that their collectives are
  // costed together (most of the time at thousands of ranks); then each
  // simulated as predict() would, side by side on the caller's workers.
  const std::size_t n = setup.policies.size();
  std::vector<std::optional<PolicyPlan>> plans(n);
  in_parallel(n, [&](std::size_t k) {
    if (!setup.policies[k]->learns) {
      plans[k] = setup.policies[k]->make_plan(setup.run.job.plan_request(setup.run.ranks));
    }
  });
  std::vector<const Plan*> made;
  for (const auto& p : plans) {
    if (p) made.push_back(&p->plan);
  }
  costs.precompute(made);
  std::vector<std::vector<Observer*>> watching(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (observers) watching[k] = observers(*setup.policies[k]);
  }
  std::vector<std::optional<Prediction>> predictions(n);
  in_parallel(n, [&](std::size_t k) {
    const Policy& p = *setup.policies[k];
    if (!plans[k]) {
      predictions[k] = predict(p, setup.run, costs, std::move(watching[k]));
      return;
    }
    SimulationResult result =
        simulate(plans[k]->plan, costs, machine_of(setup.run), std::move(watching[k]));
    predictions[k] = Prediction{std::move(*plans[k]), std::move(result)};
  });
  for (std::size_t k = 0; k < n; ++k) {
    r.predictions.push_back(
        prediction_summary(*setup.policies[k], setup.run, *predictions[k], setup.network));
  }
  add_speedups(r.predictions);
  if (setup.policy != "all" && setup.policy != "traditional")
    r.predictions.erase(r.predictions.begin());
  r.check = check_recorded(setup);
  for (auto& p : r.predictions) {
    p["assumptions"] = r.assumptions;
    if (r.check) p["recorded_check"] = r.check->json();
  }
  return r;
}

}  // namespace cinesched
