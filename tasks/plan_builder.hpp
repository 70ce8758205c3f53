#pragma once
/// @brief PlanBuilder: the image-level vocabulary policies write plans in.
///
/// A policy decides the order; the builder knows the data each task makes
/// and needs, its bytes, and where images are, so every policy's plan is
/// consistent by construction.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "runtime/plan.hpp"
#include "tasks/plan_request.hpp"

namespace cinesched {

/// The most render tasks R(p,i) (ranks x images) a plan may hold: 2^24, 40
/// times the paper's largest run (4096 ranks x 100 images). PlanBuilder
/// refuses more (std::invalid_argument); policies/plan_size.hpp also sizes
/// a plan against a rank's memory before it is built.
inline constexpr std::uint64_t kMaxPlanRenders = std::uint64_t(1) << 24;

/// Why `request` exceeds kMaxPlanRenders, naming its ranks and images, or "".
std::string plan_renders_problem(const PlanRequest& request);

class PlanBuilder {
 public:
  /// A plan for `request`, which must outlive the builder. Throws
  /// std::invalid_argument beyond kMaxPlanRenders.
  explicit PlanBuilder(const PlanRequest& request);

  const PlanRequest& request() const { return request_; }
  int ranks() const { return ranks_; }

  /// R(p,i). `after`: extra ordering edges (a policy's barriers).
  TaskId render(int rank, int image, std::vector<TaskId> after = {});
  /// C(i): composites image i; the whole image ends on `root`.
  TaskId composite(int image, int root = 0, std::vector<TaskId> after = {});
  /// MC(B): one multi-image composite; image B[k] ends on owners[k].
  TaskId multi_composite(std::span<const int> images, std::span<const int> owners,
                         std::vector<TaskId> after = {});
  /// G(B): brings the images of B to `root`.
  TaskId gather(std::span<const int> images, int root = 0, std::vector<TaskId> after = {});
  /// W: rank writes the images of B it holds to the database.
  TaskId write(int rank, std::span<const int> images, std::vector<TaskId> after = {});

  /// The R(p,i) tasks added so far of `images`, every rank's: what a
  /// barrier after a batch's renders waits for.
  std::vector<TaskId> renders(std::span<const int> images) const;

  /// The rank holding final image i now, if it was composited.
  std::optional<int> image_rank(int image) const;

  Plan take() { return std::move(plan_); }

  /// Transient bytes a composite of `images` images needs on one rank.
  static std::uint64_t composite_scratch(const PlanRequest& request, int images);

 private:
  const PlanRequest& request_;
  int ranks_;
  Plan plan_;
  std::vector<std::vector<std::optional<DataId>>> sub_images_;  // [image][rank]
  std::vector<std::optional<DataId>> final_;                    // [image]
};

}  // namespace cinesched
