#pragma once
/// @brief How many of a step's views fit a time budget, by the simulator.
///
/// The paper's motivation: a faster order renders more images in the same
/// time. Given T seconds per step, a Session renders the largest prefix of
/// the requested views (they come in priority order) whose predicted step
/// time fits. The prediction is the replay model (runtime/simulator.hpp on
/// tasks/image_cost_model.hpp) on the previous step's measured per-view
/// render costs and active pixels (estimated ones before any step ran),
/// scaled by how far that model missed the previous step's real time.
#include <string>

#include "composite/composite_cost.hpp"
#include "runtime/simulator.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

/// What a step measured, the same on every rank, and how the model did on it.
struct StepCosts {
  MeasuredRun run;   // per-view R(p,i) and active pixels of the step's views
  double scale = 1;  // measured step seconds / simulated run seconds
  /// The collectives' rates: the shared-memory preset (fitted on the
  /// machine cinesched was developed on) until a step measured them, then
  /// that preset's compositing and scan rates fitted to the step's own
  /// composites (calibrate()).
  NetworkModel network = network_preset("shared-memory");
  /// Which of the two, and the rates, for the StepReport.
  std::string network_note = kPresetNetworkNote;
  static constexpr const char* kPresetNetworkNote =
      "shared-memory preset (rates fitted on the development machine; no step measured yet)";
};

struct ViewChoice {
  int views = 0;                 // how many of the requested views to render (at least 1)
  double predicted_seconds = 0;  // for that many
};

/// Simulated run seconds of `policy`'s plan for `request`, on `costs`
/// (whose per-view figures are reused cyclically when `request` has more
/// views than were measured).
double simulated_seconds(const Policy& policy, const PlanRequest& request, const MeasuredRun& costs,
                         const NetworkModel& network, const SimulatedMachine& machine);

/// The largest number of `request.images` views whose predicted step time
/// fits `seconds` (at least one, even if that does not fit).
ViewChoice choose_views(const Policy& policy, const PlanRequest& request, const StepCosts& costs,
                        const SimulatedMachine& machine, double seconds);

}  // namespace cinesched
