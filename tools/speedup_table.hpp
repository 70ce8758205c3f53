#pragma once
/// @brief The speed-up table of `render --policy all`, as in the paper's Table 1.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cinesched {

/// One row per run.json (the first is the baseline, A1): total, render,
/// composite and gather seconds, composite/render ratio, speed-up over the first.
std::string speedup_table(const std::vector<nlohmann::ordered_json>& runs);
std::string speedup_csv(const std::vector<nlohmann::ordered_json>& runs);

}  // namespace cinesched
