#include "tasks/image_tasks.hpp"

#include <fmt/format.h>

#include <chrono>

#include "composite/compositor.hpp"
#include "tasks/task_kinds.hpp"

namespace cinesched {
namespace {

// A composite's or a gather's bytes, and its calls into the counters of its
// kind: in place, as messages.
void count(ImageTaskCounters& counters, const CompositeStats& stats,
           std::atomic<std::uint64_t>& in_place, std::atomic<std::uint64_t>& as_messages) {
  counters.bytes_sent += stats.bytes_sent;
  counters.bytes_received += stats.bytes_received;
  in_place += stats.in_place_calls;
  as_messages += stats.message_calls;
}

// Only the written span can hold them: counting over the whole image read
// memory the render had not touched.
std::uint64_t active_pixels(const Image& image) {
  std::uint64_t n = 0;
  const auto [first, last] = image.written_span();
  const std::span<const float> depth = image.depth();
#pragma omp simd reduction(+ : n)
  for (std::size_t k = first; k < last; ++k) n += depth[k] != kBackgroundDepth;
  return n;
}

void put_image(TaskContext& ctx, DataId id, Image image, ImagePool* pool) {
  std::uint64_t bytes = image.bytes();
  ctx.put(id, pool ? pool->share(std::move(image)) : std::make_shared<Image>(std::move(image)),
          bytes);
}

}  // namespace

TaskBodies image_task_bodies(const PlanRequest& request, const Renderer& renderer,
                             const std::vector<View>& views, const ScalarColouring& colouring,
                             CompositeContext& compositing, const ImageOutput& output,
                             ImageTaskCounters& counters, ImagePool* pool) {
  TaskBodies bodies;
  counters.active_pixels.assign(std::size_t(request.images), 0);
  counters.written_pixels.assign(std::size_t(request.images), 0);
  counters.written_first.assign(std::size_t(request.images), 0);
  counters.drawn_pixels.assign(std::size_t(request.images), 0);
  counters.render_seconds.assign(std::size_t(request.images), 0.0);
  bodies[kinds::render] = [&request, &renderer, &views, &colouring, &output, &counters,
                           pool](TaskContext& ctx) {
    int image = int(ctx.task().args.at(0));
    Image out = pool ? pool->take(request.type, request.width, request.height)
                     : Image(request.type, request.width, request.height);
    const auto start = std::chrono::steady_clock::now();
    renderer.render(views.at(image), out, colouring);
    counters.render_seconds.at(image) =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    counters.active_pixels.at(image) = active_pixels(out);  // one R per image and rank
    const auto [first, last] = out.written_span();
    counters.written_pixels.at(image) = last - first;
    counters.written_first.at(image) = first;
    counters.drawn_pixels.at(image) = out.drawn_pixels();
    if (output.on_subimage) output.on_subimage(image, out);
    put_image(ctx, ctx.local_outputs().at(0), std::move(out), pool);
  };

  bodies[kinds::composite] = [&request, &compositing, &counters, pool](TaskContext& ctx) {
    const Image& local = ctx.get<Image>(ctx.local_inputs().at(0));
    int root = int(ctx.task().args.at(1));
    CompositeStats stats;
    auto result = composite_image(compositing, local, root, request.compositor, stats);
    count(counters, stats, counters.composites_in_place, counters.composites_as_messages);
    if (result) put_image(ctx, ctx.local_outputs().at(0), std::move(*result), pool);
  };

  bodies[kinds::multi_composite] = [&request, &compositing, &counters, pool](TaskContext& ctx) {
    const Plan& plan = ctx.plan();
    std::vector<const Image*> locals;
    for (DataId in : ctx.local_inputs()) locals.push_back(&ctx.get<Image>(in));
    std::vector<int> owners;
    for (DataId out : ctx.task().outputs) owners.push_back(plan.data()[out].rank);
    CompositeStats stats;
    std::vector<Image> owned =
        multi_composite(compositing, locals, owners, request.compositor, stats);
    count(counters, stats, counters.composites_in_place, counters.composites_as_messages);
    auto outs = ctx.local_outputs();
    if (owned.size() != outs.size()) {
      throw std::logic_error(fmt::format("multi-composite returned {} images, this rank owns {}",
                                         owned.size(), outs.size()));
    }
    for (std::size_t k = 0; k < outs.size(); ++k)
      put_image(ctx, outs[k], std::move(owned[k]), pool);
  };

  bodies[kinds::gather] = [&compositing, &counters, pool](TaskContext& ctx) {
    const Plan& plan = ctx.plan();
    const Task& task = ctx.task();
    if (task.outputs.empty()) return;  // every image already on root
    int root = plan.data()[task.outputs.front()].rank;
    std::vector<int> owners;
    for (DataId in : task.inputs) owners.push_back(plan.data()[in].rank);
    // The images stay in the data store: the gather encodes them from there.
    std::vector<const Image*> mine;
    for (DataId in : ctx.local_inputs()) mine.push_back(&ctx.get<Image>(in));
    CompositeStats stats;
    std::vector<Image> all = gather_images(compositing, mine, owners, root, stats);
    count(counters, stats, counters.gathers_in_place, counters.gathers_as_messages);
    if (ctx.rank() == root) {
      for (std::size_t k = 0; k < all.size(); ++k)
        put_image(ctx, task.outputs[k], std::move(all[k]), pool);
    }
  };

  bodies[kinds::write] = [&output, &counters](TaskContext& ctx) {
    auto ins = ctx.local_inputs();
    for (std::size_t k = 0; k < ins.size(); ++k) {
      int image = int(ctx.task().args.at(k));
      const Image& img = ctx.get<Image>(ins[k]);
      if (output.on_image) output.on_image(image, img);
      ++counters.images_written;
    }
  };
  return bodies;
}

}  // namespace cinesched
