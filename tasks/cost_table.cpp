#include "tasks/cost_table.hpp"

#include <stdexcept>
#include <string>

namespace cinesched {

CostTable CostTable::from_run(const nlohmann::json& run) {
  auto need = [&](const nlohmann::json& j, const char* key) -> const nlohmann::json& {
    if (!j.contains(key)) throw std::invalid_argument(std::string("run.json has no '") + key + "'");
    return j.at(key);
  };
  CostTable t;
  t.ranks = need(run, "ranks").get<int>();
  t.images = need(run, "images").get<int>();
  t.render.assign(std::size_t(t.ranks) * t.images, 0.0);
  const auto& per_rank = need(run, "per_rank");
  if (int(per_rank.size()) != t.ranks)
    throw std::invalid_argument("run.json: per_rank is not one entry per rank");
  for (const auto& r : per_rank) {
    int p = need(r, "rank").get<int>();
    auto costs = need(r, "render_costs").get<std::vector<double>>();
    if (int(costs.size()) != t.images || p < 0 || p >= t.ranks) {
      throw std::invalid_argument("run.json: render_costs of rank " + std::to_string(p) +
                                  " does not have one entry per image");
    }
    std::copy(costs.begin(), costs.end(), t.render.begin() + std::ptrdiff_t(p) * t.images);
  }
  const double n = t.images;
  const double composite = need(run, "composite_seconds").get<double>() / n;
  const double gather = need(run, "gather_seconds").get<double>() / n;
  std::string policy = need(run, "policy").get<std::string>();
  if (policy == "adaptive" && run.contains("policy_details")) {
    policy = run["policy_details"].value("chosen_policy", policy);  // what really ran
  }
  if (policy == "traditional" || policy == "render-then-composite") {
    t.composite_per_image = composite;
  } else {
    t.multi_composite_per_image = composite;
    t.gather_per_image = gather;
  }
  t.measured = true;
  return t;
}

CostTable CostTable::from_runs(const std::vector<nlohmann::ordered_json>& runs) {
  if (runs.empty()) throw std::invalid_argument("no run to take costs from");
  CostTable t = from_run(runs.front());
  for (const auto& run : runs) {
    const CostTable other = from_run(run);
    if (t.composite_per_image == 0) t.composite_per_image = other.composite_per_image;
    if (t.multi_composite_per_image == 0) {
      t.multi_composite_per_image = other.multi_composite_per_image;
      t.gather_per_image = other.gather_per_image;
    }
  }
  return t;
}

}  // namespace cinesched
