#pragma once
/// @brief The policies (what a Policy is: tasks/policy.hpp), by name.
#include <string>
#include <string_view>
#include <vector>

#include <cinesched/tasks/policy.hpp>

namespace cinesched {

/// Every policy, in the order the speed-up table lists them (A1 first).
const std::vector<Policy>& policies();
/// Throws std::invalid_argument naming the allowed names if unknown.
const Policy& find_policy(std::string_view name);
/// "traditional, render-then-composite, ..." for messages and --help.
std::string policy_names();

}  // namespace cinesched
