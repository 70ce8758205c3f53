// Fuzz target: `cinesched replay` on the file it is given (a `render --trace`
// Chrome trace, a run.json or a synth-trace file): parse_measured_run, then
// the steps study/replay.cpp takes with what it read (the recorded
// plan and the network fitted to it, the cost model, every policy's plan
// simulated on it). Bad input must end where replay reports exit 2
// (std::invalid_argument, which MeasuredRunError is, or BudgetError); the
// numbers of a replay that runs must be finite.
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "policies/policy.hpp"
#include "runtime/simulator.hpp"
#include "tasks/image_cost_model.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/policy_plan.hpp"
#include "tests/fuzz/fuzz_check.hpp"
#include "tests/fuzz/measured_run_checks.hpp"

namespace cinesched {
namespace {

void replay(const MeasuredRun& run) {
  NetworkModel network;
  if (run.source == "synth-trace") {
    network = network_preset("gemini");
  } else {
    Job recorded = run.job;
    recorded.budget_bytes = kUnlimitedBytes;
    const PolicyPlan plan = find_policy(run.policy).make_plan(recorded.plan_request(run.ranks));
    network = calibrate(run, plan.plan, network_preset("shared-memory"));
  }
  FUZZ_CHECK(std::isfinite(network.latency_seconds) && network.latency_seconds > 0,
             "the fitted latency");
  FUZZ_CHECK(
      std::isfinite(network.composite_bytes_per_second) && network.composite_bytes_per_second > 0,
      "the fitted compositing rate");
  FUZZ_CHECK(std::isfinite(network.scan_pixels_per_second) && network.scan_pixels_per_second > 0,
             "the fitted scan rate");
  Job job = run.job;
  job.measured = std::make_shared<MeasuredRun>(run);
  const ImageCostModel costs(run, network);
  for (const Policy& p : policies()) {
    const PolicyPlan plan = p.make_plan(job.plan_request(run.ranks));
    const SimulationResult r = simulate(plan.plan, costs,
                                        {.threads = run.threads,
                                         .memory_budget = job.budget_bytes,
                                         .cores_per_rank = run.cores_per_rank,
                                         .collective_threads = kCollectiveCoreShare});
    FUZZ_CHECK(std::isfinite(r.seconds) && r.seconds >= 0, "a predicted time");
  }
}

}  // namespace
}  // namespace cinesched

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cinesched;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::optional<MeasuredRun> run;
  try {
    run = parse_measured_run(text, "fuzz.json", std::nullopt);
  } catch (const MeasuredRunError&) {
    return 0;
  }
  check_measured_run(*run);
  try {
    replay(*run);
  } catch (const std::invalid_argument&) {  // a policy the file names that does not exist
  } catch (const BudgetError&) {            // a recorded budget no plan fits
  }
  return 0;
}
