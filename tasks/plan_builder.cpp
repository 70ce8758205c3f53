#include "tasks/plan_builder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

// A worker that can either render or write renders first: a render feeds
// the next collective, which other ranks may already wait in, while a
// write only ends in a file.
constexpr int kRenderPriority = 1;
constexpr int kWritePriority = 0;

// Checked before the builder's own tables are sized by it.
const PlanRequest& checked(const PlanRequest& request) {
  if (std::string why = plan_renders_problem(request); !why.empty())
    throw std::invalid_argument(why);
  return request;
}

}  // namespace

std::string plan_renders_problem(const PlanRequest& request) {
  const std::uint64_t renders =
      std::uint64_t(std::max(request.ranks, 0)) * std::uint64_t(std::max(request.images, 0));
  if (renders <= kMaxPlanRenders) return {};
  return fmt::format(
      "{} ranks x {} images make a plan of {} render tasks, more than the {} a plan may hold",
      request.ranks, request.images, renders, kMaxPlanRenders);
}

PlanBuilder::PlanBuilder(const PlanRequest& request)
    : request_(checked(request)),
      ranks_(request.ranks),
      plan_(request.ranks),
      sub_images_(request.images, std::vector<std::optional<DataId>>(request.ranks)),
      final_(request.images) {}

std::uint64_t PlanBuilder::composite_scratch(const PlanRequest& request, int images) {
  // The compositors hold, per image, this rank's encoded outgoing pieces and
  // the incoming pieces of its own span (together at most two images' worth
  // when no pixel is background, run-length headers included), plus the
  // span being composited. Three images' worth bounds it for every algorithm.
  return 3 * request.image_bytes() * std::uint64_t(images);
}

TaskId PlanBuilder::render(int rank, int image, std::vector<TaskId> after) {
  DataId out = plan_.add_data(fmt::format("sub{}@{}", image, rank), rank, request_.image_bytes());
  sub_images_.at(image).at(rank) = out;
  return plan_.add_task({.kind = kinds::render,
                         .name = fmt::format("R({},{})", rank, image),
                         .rank = rank,
                         .outputs = {out},
                         .after = std::move(after),
                         .priority = kRenderPriority,
                         .args = {image}});
}

std::vector<TaskId> PlanBuilder::renders(std::span<const int> images) const {
  std::vector<TaskId> out;
  for (int i : images) {
    for (int r = 0; r < ranks_; ++r) {
      if (const auto& sub = sub_images_.at(i).at(r)) out.push_back(plan_.producer(*sub));
    }
  }
  return out;
}

TaskId PlanBuilder::composite(int image, int root, std::vector<TaskId> after) {
  Task t{.kind = kinds::composite, .name = fmt::format("C({})", image), .rank = kCollective};
  for (int r = 0; r < ranks_; ++r) {
    auto sub = sub_images_.at(image).at(r);
    if (!sub) throw std::logic_error(fmt::format("C({}) before R({},{})", image, r, image));
    t.inputs.push_back(*sub);
  }
  DataId out = plan_.add_data(fmt::format("img{}@{}", image, root), root, request_.image_bytes());
  final_.at(image) = out;
  t.outputs = {out};
  t.after = std::move(after);
  t.scratch_bytes = composite_scratch(request_, 1);
  t.args = {image, root};
  return plan_.add_task(std::move(t));
}

TaskId PlanBuilder::multi_composite(std::span<const int> images, std::span<const int> owners,
                                    std::vector<TaskId> after) {
  Task t{.kind = kinds::multi_composite, .rank = kCollective};
  t.name = fmt::format("MC({}..{})", images.front(), images.back());
  for (std::size_t k = 0; k < images.size(); ++k) {
    int image = images[k];
    for (int r = 0; r < ranks_; ++r) {
      auto sub = sub_images_.at(image).at(r);
      if (!sub) throw std::logic_error(fmt::format("MC of {} before R({},{})", image, r, image));
      t.inputs.push_back(*sub);
    }
    DataId out = plan_.add_data(fmt::format("img{}@{}", image, owners[k]), owners[k],
                                request_.image_bytes());
    final_.at(image) = out;
    t.outputs.push_back(out);
    t.args.push_back(image);
  }
  t.after = std::move(after);
  t.scratch_bytes = composite_scratch(request_, int(images.size()));
  return plan_.add_task(std::move(t));
}

TaskId PlanBuilder::gather(std::span<const int> images, int root, std::vector<TaskId> after) {
  Task t{.kind = kinds::gather, .rank = kCollective};
  t.name = fmt::format("G({}..{})", images.front(), images.back());
  std::vector<std::uint64_t> sent(ranks_, 0);
  for (int image : images) {
    auto at = final_.at(image);
    if (!at) throw std::logic_error(fmt::format("gather of image {} before its composite", image));
    if (plan_.data()[*at].rank == root) continue;  // already there: nothing moves
    t.args.push_back(image);                       // one per input: which image it is
    t.inputs.push_back(*at);
    sent[plan_.data()[*at].rank] += request_.image_bytes();
    DataId out = plan_.add_data(fmt::format("img{}@{}", image, root), root, request_.image_bytes());
    t.outputs.push_back(out);
    final_.at(image) = out;
  }
  // A sender hands copies of its images to the gather.
  t.scratch_bytes = *std::max_element(sent.begin(), sent.end());
  t.after = std::move(after);
  return plan_.add_task(std::move(t));
}

TaskId PlanBuilder::write(int rank, std::span<const int> images, std::vector<TaskId> after) {
  Task t{.kind = kinds::write, .rank = rank, .priority = kWritePriority};
  // An explorable image goes to OpenEXR through a 5-float-per-pixel buffer.
  if (request_.type == ImageType::explorable) {
    t.scratch_bytes = std::uint64_t(request_.width) * request_.height * 5 * sizeof(float);
  }
  t.name = images.size() == 1 ? fmt::format("W({})", images.front())
                              : fmt::format("W({}..{})@{}", images.front(), images.back(), rank);
  for (int image : images) {
    auto at = final_.at(image);
    if (!at || plan_.data()[*at].rank != rank) {
      throw std::logic_error(
          fmt::format("write of image {} on rank {} where it is not", image, rank));
    }
    t.inputs.push_back(*at);
    t.args.push_back(image);
  }
  t.after = std::move(after);
  return plan_.add_task(std::move(t));
}

std::optional<int> PlanBuilder::image_rank(int image) const {
  auto at = final_.at(image);
  if (!at) return std::nullopt;
  return plan_.data()[*at].rank;
}

}  // namespace cinesched
