#include "tools/speedup_table.hpp"

#include <fmt/format.h>

namespace cinesched {
namespace {

double seconds(const nlohmann::ordered_json& run, const char* key) {
  return run.at(key).get<double>();
}

// "adaptive: pipelined": the row of a policy that chose another says which.
std::string policy_label(const nlohmann::ordered_json& run) {
  std::string name = run.at("policy").get<std::string>();
  if (run.contains("policy_details") && run["policy_details"].contains("chosen_policy")) {
    name += ": " + run["policy_details"]["chosen_policy"].get<std::string>();
  }
  return name;
}

// A column's seconds: three decimals, or (from 100,000 seconds, which only
// extreme costs give) three significant digits that fit the column.
std::string seconds_text(double s) {
  return s < 1e5 ? fmt::format("{:.3f}", s) : fmt::format("{:.2e}", s);
}

}  // namespace

std::string speedup_table(const std::vector<nlohmann::ordered_json>& runs) {
  if (runs.empty()) return {};
  const auto& first = runs.front();
  const bool predicted = first.value("predicted", false);
  std::string out = fmt::format(
      "{} images {} {} on {} ranks, {} workload, {} camera{}\n", first.at("images").get<int>(),
      first.at("resolution").get<std::string>(), first.at("image_type").get<std::string>(),
      first.at("ranks").get<int>(), first.at("workload").get<std::string>(),
      first.at("camera").get<std::string>(), predicted ? " (predicted)" : "");
  out += fmt::format("{:<24}{:>5}{:>7}{:>10} |{:>9}{:>10}{:>10}{:>10}{:>9}{:>7}{:>10}\n", "policy",
                     "alg", "batch", "setup s", "total s", "render s", "compos. s", "gather s",
                     "write s", "C/R", "speed-up");
  const double base = seconds(first, "total_seconds");
  for (const auto& run : runs) {
    double render = seconds(run, "render_seconds");
    // Replay states the speed-up over traditional whatever rows it shows.
    const double speedup = run.contains("speedup_over_traditional")
                               ? run["speedup_over_traditional"].get<double>()
                               : base / seconds(run, "total_seconds");
    out += fmt::format("{:<24}{:>5}{:>7}{:>10} |{:>9}{:>10}{:>10}{:>10}{:>9}{:>7.2f}{:>9.2f}x\n",
                       policy_label(run), run.at("paper_algorithm").get<std::string>(),
                       run.at("batch_size").get<int>(),
                       run.contains("setup_seconds") ? seconds_text(seconds(run, "setup_seconds"))
                                                     : std::string("-"),
                       seconds_text(seconds(run, "total_seconds")), seconds_text(render),
                       seconds_text(seconds(run, "composite_seconds")),
                       seconds_text(seconds(run, "gather_seconds")),
                       seconds_text(seconds(run, "write_seconds")),
                       render > 0 ? seconds(run, "composite_seconds") / render : 0.0, speedup);
  }
  if (predicted) {
    out +=
        "Predicted: the plans run in virtual time on the recorded costs (cinesched replay);\n"
        "render, composite, gather and write are busy seconds of the slowest rank; speed-up\n"
        "is over traditional. No setup: BVH builds and first touches are not modelled.\n";
    return out;
  }
  const int repeat = first.value("repeat", 1);
  out += fmt::format(
      "setup s: one-time, not in total (BVH build and first touch of the image memory).\n"
      "Right of '|': per time step, steady state from the first image{}; render, composite,\n"
      "gather and write are busy seconds of the slowest rank; speed-up is over the first row.\n",
      repeat > 1 ? fmt::format(" (the last of {} runs)", repeat) : std::string());
  return out;
}

std::string speedup_csv(const std::vector<nlohmann::ordered_json>& runs) {
  std::string out =
      "policy,algorithm,batch_size,total_seconds,render_seconds,composite_seconds,gather_seconds,"
      "speedup_over_first,write_seconds,setup_seconds,bvh_build_seconds,first_touch_seconds\n";
  if (runs.empty()) return out;
  const double base = seconds(runs.front(), "total_seconds");
  for (const auto& run : runs) {
    out += fmt::format("{},{},{},{:.6f},{:.6f},{:.6f},{:.6f},{:.4f},{:.6f},{:.6f},{:.6f},{:.6f}\n",
                       run.at("policy").get<std::string>(),
                       run.at("paper_algorithm").get<std::string>(),
                       run.at("batch_size").get<int>(), seconds(run, "total_seconds"),
                       seconds(run, "render_seconds"), seconds(run, "composite_seconds"),
                       seconds(run, "gather_seconds"), base / seconds(run, "total_seconds"),
                       seconds(run, "write_seconds"), seconds(run, "setup_seconds"),
                       seconds(run, "bvh_build_seconds"), seconds(run, "first_touch_seconds"));
  }
  return out;
}

}  // namespace cinesched
