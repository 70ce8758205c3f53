#include <stdexcept>

#include "policies/paper_policies.hpp"
#include "policies/policy.hpp"

namespace cinesched {

const std::vector<Policy>& policies() {
  static const std::vector<Policy> all = {
      {"traditional", "A1", "R(*,1) C(1) R(*,2) C(2) ...: one barrier per image", plan_traditional},
      {"render-then-composite", "A2", "all renders, a barrier, then C(1) ... C(n)",
       plan_render_then_composite},
      {"multi-composite", "A3", "all renders, one multi-image composite, gather to rank 0",
       plan_multi_composite},
      {"no-gather", "A4", "A3 without the gather: owners write their images", plan_no_gather},
      {"render-composite-overlap", "",
       "A2 without its barrier: C(i) starts once image i is rendered everywhere, while later "
       "renders go on",
       plan_render_composite_overlap},
      {"pipelined", "", "A4 in batches whose renders overlap the previous batch's composite",
       plan_pipelined},
      {"adaptive", "",
       "the policy whose plan the simulator finishes first, on measured or "
       "estimated costs",
       plan_adaptive, /*learns=*/true},
  };
  return all;
}

std::string policy_names() {
  std::string names;
  for (const Policy& p : policies()) names += (names.empty() ? "" : ", ") + std::string(p.name);
  return names;
}

const Policy& find_policy(std::string_view name) {
  for (const Policy& p : policies()) {
    if (p.name == name) return p;
  }
  throw std::invalid_argument("unknown policy '" + std::string(name) +
                              "'; allowed: " + policy_names());
}

}  // namespace cinesched
