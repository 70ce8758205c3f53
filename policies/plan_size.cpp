#include "policies/plan_size.hpp"

#include <fmt/format.h>

#include <new>

#include "runtime/memory_budget.hpp"

namespace cinesched {
namespace {

// Bytes per render task R(p,i) of a plan (the most of any policy that does
// not learn; the adaptive policy, which holds its candidates' plans at once;
// Plan::to_json's tree and text): the peak resident size of `cinesched plan`
// at 256 ranks x 1000 images (x 200 for adaptive) over that of a 1-task
// plan, per render task, rounded up (docs/RELIABILITY.md, "Plans are sized").
constexpr std::uint64_t kPlanBytesPerRender = 700;
constexpr std::uint64_t kLearningPlanBytesPerRender = 2400;
constexpr std::uint64_t kJsonBytesPerRender = 2000;

std::uint64_t renders(const PlanRequest& request) {
  return std::uint64_t(std::max(request.ranks, 0)) * std::uint64_t(std::max(request.images, 0));
}

}  // namespace

std::uint64_t plan_build_bytes(const Policy& policy, const PlanRequest& request, bool as_json) {
  const std::uint64_t per_render =
      (policy.learns ? kLearningPlanBytesPerRender : kPlanBytesPerRender) +
      (as_json ? kJsonBytesPerRender : 0);
  return renders(request) * per_render;
}

std::string plan_size_problem(const Policy& policy, const PlanRequest& request,
                              std::uint64_t memory_bytes, bool as_json) {
  if (std::string why = plan_renders_problem(request); !why.empty()) return why;
  const std::uint64_t n = renders(request);
  const auto usable = std::uint64_t(double(memory_bytes) * kPlanMemoryShare);
  if (const std::uint64_t bytes = plan_build_bytes(policy, request, as_json); bytes > usable) {
    return fmt::format(
        "{} ranks x {} images make a plan of {} render tasks, which takes about {} to {} under "
        "{}, more than the {} a plan may take of the {} of memory per rank here",
        request.ranks, request.images, n, format_bytes(bytes), as_json ? "build and print" : "build",
        policy.name, format_bytes(usable), format_bytes(memory_bytes));
  }
  return {};
}

PolicyPlan make_plan_within(const Policy& policy, const PlanRequest& request,
                            std::uint64_t memory_bytes) {
  if (std::string why = plan_size_problem(policy, request, memory_bytes); !why.empty())
    throw PlanSizeError(why);
  try {
    PolicyPlan p = policy.make_plan(request);
    p.plan.validate();
    return p;
  } catch (const std::bad_alloc&) {
    throw PlanSizeError(
        fmt::format("out of memory building {}'s plan of {} ranks x {} images ({} render tasks)",
                    policy.name, request.ranks, request.images, renders(request)));
  }
}

std::string plan_memory_problem(const PlanRequest& request, const Plan& plan, int rank,
                                std::uint64_t memory_per_rank) {
  const std::uint64_t peak = plan.sequential_peak(rank);
  const auto usable = std::uint64_t(double(memory_per_rank) * kImageMemoryShare);
  if (peak <= usable) return {};
  return fmt::format(
      "{}x{} {} images: the plan holds {} at once on rank {} ({} per image, with its "
      "sub-images and compositing buffers), more than the {} its images may take of the {} of "
      "memory per rank here; choose a smaller resolution or run fewer ranks per node",
      request.width, request.height, to_string(request.type), format_bytes(peak), rank,
      format_bytes(request.image_bytes()), format_bytes(usable), format_bytes(memory_per_rank));
}

}  // namespace cinesched
