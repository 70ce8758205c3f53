#pragma once
/// @brief The size of a plan, checked before it is built: a stated limit on
/// its render tasks, and the memory building it takes against what a rank has.
///
///   PolicyPlan p = make_plan_within(find_policy("traditional"), job.plan_request(ranks),
///                                   memory_per_rank(comm));  // or throws PlanSizeError
#include <cstdint>
#include <stdexcept>
#include <string>

#include "tasks/plan_builder.hpp"
#include "tasks/policy.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {

/// A plan that cannot be built here: beyond kMaxPlanRenders, beyond the
/// memory given, or out of memory while it was built. Bad input: the
/// message names the ranks, the images and the limit.
class PlanSizeError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// The share of a rank's memory a plan may take while it is built.
inline constexpr double kPlanMemoryShare = 0.75;

/// Bytes building `policy`'s plan for `request` takes at most
/// (measured per render task; the adaptive policy holds every candidate's
/// plan at once). `as_json`: and Plan::to_json's
/// tree and text of it, as `cinesched plan` prints.
std::uint64_t plan_build_bytes(const Policy& policy, const PlanRequest& request,
                               bool as_json = false);

/// Why that plan cannot be built within kMaxPlanRenders and
/// kPlanMemoryShare of `memory_bytes`, or "".
std::string plan_size_problem(const Policy& policy, const PlanRequest& request,
                              std::uint64_t memory_bytes, bool as_json = false);

/// policy.make_plan(request) once plan_size_problem found nothing, and
/// validated; a std::bad_alloc while it is built is a PlanSizeError too.
PolicyPlan make_plan_within(const Policy& policy, const PlanRequest& request,
                            std::uint64_t memory_bytes);

/// The share of a rank's memory that a plan's images may take in the plan's
/// own order (Plan::sequential_peak, the least any run of it holds): the
/// rest is for the geometry, its BVH, MPI's buffers and the process.
inline constexpr double kImageMemoryShare = 0.75;

/// Why the images and compositing buffers `plan` holds at once on `rank`
/// do not fit kImageMemoryShare of `memory_per_rank`, naming the image
/// size, or "". Renders that run ahead under an unlimited budget may hold
/// more: a memory budget bounds that.
std::string plan_memory_problem(const PlanRequest& request, const Plan& plan, int rank,
                                std::uint64_t memory_per_rank);

}  // namespace cinesched
