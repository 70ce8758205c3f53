#include "tools/speedup_table.hpp"

#include <fmt/format.h>

namespace cinesched {
namespace {

double seconds(const nlohmann::ordered_json& run, const char* key) { return run.at(key).get<double>(); }

}  // namespace

std::string speedup_table(const std::vector<nlohmann::ordered_json>& runs) {
  if (runs.empty()) return {};
  const auto& first = runs.front();
  std::string out = fmt::format(
      "{} images {} {} on {} ranks, {} workload, {} camera\n", first.at("images").get<int>(),
      first.at("resolution").get<std::string>(), first.at("image_type").get<std::string>(),
      first.at("ranks").get<int>(), first.at("workload").get<std::string>(),
      first.at("camera").get<std::string>());
  out += fmt::format("{:<24}{:>5}{:>7}{:>10}{:>10}{:>11}{:>9}{:>8}{:>10}\n", "policy", "alg", "batch",
                     "total s", "render s", "compos. s", "gather s", "C/R", "speed-up");
  const double base = seconds(first, "total_seconds");
  for (const auto& run : runs) {
    double render = seconds(run, "render_seconds");
    out += fmt::format("{:<24}{:>5}{:>7}{:>10.3f}{:>10.3f}{:>11.3f}{:>9.3f}{:>8.2f}{:>9.2f}x\n",
                       run.at("policy").get<std::string>(),
                       run.at("paper_algorithm").get<std::string>(), run.at("batch_size").get<int>(),
                       seconds(run, "total_seconds"), render, seconds(run, "composite_seconds"),
                       seconds(run, "gather_seconds"),
                       render > 0 ? seconds(run, "composite_seconds") / render : 0.0,
                       base / seconds(run, "total_seconds"));
  }
  return out;
}

std::string speedup_csv(const std::vector<nlohmann::ordered_json>& runs) {
  std::string out =
      "policy,algorithm,batch_size,total_seconds,render_seconds,composite_seconds,gather_seconds,"
      "speedup_over_first\n";
  if (runs.empty()) return out;
  const double base = seconds(runs.front(), "total_seconds");
  for (const auto& run : runs) {
    out += fmt::format("{},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.4f}\n",
                       run.at("policy").get<std::string>(),
                       run.at("paper_algorithm").get<std::string>(), run.at("batch_size").get<int>(),
                       seconds(run, "total_seconds"), seconds(run, "render_seconds"),
                       seconds(run, "composite_seconds"), seconds(run, "gather_seconds"),
                       base / seconds(run, "total_seconds"));
  }
  return out;
}

}  // namespace cinesched
