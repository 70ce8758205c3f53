#pragma once
/// @brief ImageCostModel: the CostSource that replays image plans from a measured run.
///
/// R(p,i) costs what it cost when measured; a write costs the measured
/// seconds per image written; composites, multi-image composites and
/// gathers cost what composite/composite_cost.hpp's model says for the
/// plan's batch, rank count and owners, from the measured active pixels of
/// every sub-image, on a given network. Collectives cost the same on every
/// rank (they end when their busiest rank does).
///
/// Example:
///   MeasuredRun run = read_measured_run("trace.json", std::nullopt);
///   NetworkModel net = calibrate(run, recorded_plan, network_preset("shared-memory"));
///   ImageCostModel costs(run, net);
///   SimulationResult r = simulate(plan, costs, {.threads = run.threads});
#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "composite/composite_cost.hpp"
#include "runtime/cost_source.hpp"
#include "tasks/measured_run.hpp"

namespace cinesched {

class ImageCostModel : public CostSource {
 public:
  /// `run` must outlive the model; plans must be of run.job's images on run.ranks ranks.
  ImageCostModel(const MeasuredRun& run, NetworkModel network);

  /// Safe to ask from several threads at once (candidates simulated side by side).
  double seconds(const Plan& plan, TaskId id, int rank) const override;

  /// Costs every collective of `plans` now, those of distinct shapes side by
  /// side on oneTBB workers, so that simulating the plans afterwards finds
  /// them known: adaptive's candidates at thousands of ranks spend nearly all
  /// their time here. The same figures as costing them one by one.
  void precompute(const std::vector<const Plan*>& plans) const;
  /// What the busiest rank of collective `id` does (for calibration).
  CompositeWork collective_work(const Plan& plan, TaskId id) const;
  const NetworkModel& network() const { return network_; }

 private:
  const MeasuredRun& run_;
  NetworkModel network_;
  // By the collective's image classes, owners and root: asked once per
  // rank, and by every plan that makes the same collective.
  mutable std::unordered_map<std::string, double> collective_seconds_;
  mutable std::shared_mutex mutex_;  // over collective_seconds_
  std::vector<int> image_class_;     // per image, the first image alike with it
};

/// `base` with its per-round latency fitted to the collectives `run`
/// measured, modelled on `recorded` (the plan that ran): per collective from
/// a trace, their sum from a run.json. `fitted` (optional) gets how many
/// samples the fit used.
NetworkModel calibrate(const MeasuredRun& run, const Plan& recorded, NetworkModel base,
                       int* fitted = nullptr);

}  // namespace cinesched
