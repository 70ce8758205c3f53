#pragma once
/// @brief PolicyPlan: what a Policy (tasks/policy.hpp) makes of a Job.
#include <nlohmann/json.hpp>

#include "runtime/plan.hpp"
#include "tasks/job.hpp"
#include "tasks/policy.hpp"

namespace cinesched {

struct PolicyPlan {
  Plan plan;
  int batch_size = 0;              // images per batch (n when unbatched)
  nlohmann::ordered_json details;  // why the policy chose what it chose (run.json)
};

}  // namespace cinesched
