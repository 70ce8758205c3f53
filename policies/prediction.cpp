#include "policies/prediction.hpp"

#include <fmt/format.h>

#include <memory>

#include "policies/policy.hpp"
#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

double max_busy(const SimulationResult& r, std::initializer_list<const char*> kinds_of) {
  double worst = 0;
  for (const SimulatedRank& rank : r.ranks) {
    double busy = 0;
    for (const char* k : kinds_of) {
      auto it = rank.busy_seconds.find(k);
      if (it != rank.busy_seconds.end()) busy += it->second;
    }
    worst = std::max(worst, busy);
  }
  return worst;
}

}  // namespace

NetworkModel default_network(const MeasuredRun& run, std::string* note) {
  auto say = [&](std::string text) {
    if (note) *note = std::move(text);
  };
  if (run.source == "synth-trace") {
    say(std::string(kPaperMachineNetwork) + " (the default for synth-trace files)");
    return network_preset(kPaperMachineNetwork);
  }
  NetworkModel network = network_preset("shared-memory");
  say("shared-memory");
  if (run.source == "estimate" || run.policy.empty()) return network;
  for (const Policy& p : policies()) {
    // A learning policy's plan cannot be rebuilt from the run alone.
    if (p.name != run.policy || p.learns) continue;
    PlanRequest recorded = run.job.plan_request(run.ranks);
    recorded.budget_bytes = kUnlimitedBytes;
    int samples = 0;
    network = calibrate(run, p.make_plan(recorded).plan, network, &samples);
    say(fmt::format(
        "shared-memory fitted to {} measured {}collective{} (latency per round {:.1f} us), "
        "compositing {:.2f} GB/s, scanning {:.2f} Gpixel/s",
        samples, run.job.compositor.transport == CompositeTransport::shared ? "in-place " : "",
        samples == 1 ? "" : "s", network.latency_seconds * 1e6,
        network.composite_bytes_per_second * 1e-9, network.scan_pixels_per_second * 1e-9));
  }
  return network;
}

SimulatedMachine machine_of(const MeasuredRun& run) {
  return {.threads = run.threads,
          .memory_budget = run.job.budget_bytes,
          .cores_per_rank = run.cores_per_rank,
          .collective_threads = run.collective_core_share,
          .waiting_collective_threads = run.collective_wait_share};
}

Prediction predict(const Policy& policy, const MeasuredRun& run, const ImageCostModel& costs,
                   std::vector<Observer*> observers) {
  PlanRequest request = run.job.plan_request(run.ranks);
  if (policy.learns && !request.measured) request.measured = std::make_shared<MeasuredRun>(run);
  Prediction p{policy.make_plan(request), {}};
  p.result = simulate(p.plan.plan, costs, machine_of(run), std::move(observers));
  return p;
}

nlohmann::ordered_json prediction_summary(const Policy& policy, const MeasuredRun& run,
                                          const Prediction& prediction,
                                          const NetworkModel& network) {
  const SimulationResult& r = prediction.result;
  std::uint64_t peak = 0;
  for (const SimulatedRank& rank : r.ranks) peak = std::max(peak, rank.peak_reserved_bytes);
  nlohmann::ordered_json s;
  s["policy"] = std::string(policy.name);
  s["paper_algorithm"] = std::string(policy.paper_name);
  s["batch_size"] = prediction.plan.batch_size;
  s["predicted"] = true;
  s["source"] = run.source;
  s["network"] = network.name;
  s["ranks"] = run.ranks;
  s["images"] = run.job.images;
  s["image_type"] = std::string(to_string(run.job.type));
  s["resolution"] = fmt::format("{}x{}", run.job.width, run.job.height);
  s["workload"] = to_string(run.job.workload);
  s["camera"] = std::string(to_string(run.job.camera));
  s["total_seconds"] = r.seconds;
  s["render_seconds"] = max_busy(r, {kinds::render});
  s["composite_seconds"] = max_busy(r, {kinds::composite, kinds::multi_composite});
  s["gather_seconds"] = max_busy(r, {kinds::gather});
  s["write_seconds"] = max_busy(r, {kinds::write});
  s["peak_reserved_bytes"] = peak;
  if (prediction.plan.details.contains("chosen_policy")) {
    s["policy_details"] = {{"chosen_policy", prediction.plan.details["chosen_policy"]}};
  }
  return s;
}

void add_speedups(std::vector<nlohmann::ordered_json>& summaries) {
  if (summaries.empty()) return;
  const double base = summaries.front()["total_seconds"].get<double>();
  for (auto& s : summaries) {
    const double total = s["total_seconds"].get<double>();
    s["speedup_over_traditional"] = total > 0 ? base / total : 0.0;
  }
}

}  // namespace cinesched
