#pragma once
/// @brief CostTable: the R and C costs the paper's equations (1)-(4) take.
#include <nlohmann/json.hpp>
#include <vector>

namespace cinesched {

struct CostTable {
  int ranks = 0;
  int images = 0;
  std::vector<double> render;            // R(p,i) seconds at [p * images + i]
  double composite_per_image = 0;        // C_i: one image, composite + gather to rank 0
  double multi_composite_per_image = 0;  // C*_{1:n} / n: batched, left on owners
  double gather_per_image = 0;           // (C_{1:n} - C*_{1:n}) / n
  bool measured = false;

  double r(int p, int i) const { return render[std::size_t(p) * images + i]; }

  /// The render costs of a run.json (`per_rank[p].render_costs`); the
  /// composite figure of whatever policy that run used, per image. Throws
  /// std::invalid_argument naming the missing field.
  static CostTable from_run(const nlohmann::json& run);
  /// Several runs of one job: the render costs of the first, each composite
  /// figure from the first run that measured it (A1/A2 measure C_i, A3/A4
  /// the batched figures), so that no figure is left to the estimate.
  static CostTable from_runs(const std::vector<nlohmann::ordered_json>& runs);
};

}  // namespace cinesched
