#pragma once
/// @brief The bodies of the image task kinds (see task_kinds.hpp).
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <vector>

#include "composite/compositor.hpp"
#include "render/camera.hpp"
#include "render/renderer.hpp"
#include "runtime/executor.hpp"
#include "tasks/image_pool.hpp"
#include "tasks/plan_request.hpp"

namespace cinesched {

/// Receives each final image once, on the rank that writes it.
using ImageCallback = std::function<void(int image, const Image&)>;

/// Where images go: callbacks only, so that the bodies need no image codec
/// (a host that never writes a file never links one).
struct ImageOutput {
  ImageCallback on_image;     // W: each final image, on its owner
  ImageCallback on_subimage;  // R: each sub-image before compositing (diagnostics)
};

/// What the bodies measured on this rank.
struct ImageTaskCounters {
  std::atomic<std::uint64_t> bytes_sent{0};
  std::atomic<std::uint64_t> bytes_received{0};
  std::atomic<std::uint64_t> images_written{0};
  /// Composite calls (C(i) and MC) and gathers that ran in place through
  /// the node-shared arena or as messages (composite/compositor.hpp's
  /// CompositeStats): the same on every rank, as each call's path is agreed.
  std::atomic<std::uint64_t> composites_in_place{0}, composites_as_messages{0};
  std::atomic<std::uint64_t> gathers_in_place{0}, gathers_as_messages{0};
  /// Non-background pixels of this rank's sub-image i, set by R(p,i): what
  /// active-pixel compositing moves, for replay's cost model.
  std::vector<std::uint64_t> active_pixels;
  /// Pixels of sub-image i's Image::written_span(), set by R(p,i): what the
  /// compositor scans of it.
  std::vector<std::uint64_t> written_pixels;
  /// The index of that span's first pixel: where in the frame its active
  /// pixels lie, which decides which ranks composite them.
  std::vector<std::uint64_t> written_first;
  /// Pixels of sub-image i's Image::drawn() bands, set by R(p,i): what the
  /// compositor reads of it (the rest of its written span is background).
  std::vector<std::uint64_t> drawn_pixels;
  /// Seconds R(p,i) spent rendering sub-image i here (its body's own clock).
  std::vector<double> render_seconds;
};

/// The bodies for the plan of `request`, rendering `views` with `renderer` and
/// compositing on `compositing` (built on the executor's communicator);
/// `counters.active_pixels`, `written_pixels`, `written_first`, `drawn_pixels` and
/// `render_seconds` are sized to `request.images` here.
/// Everything passed is referenced, not copied, and must outlive the run. With `pool`, images are
/// taken from it and return to it when released.
TaskBodies image_task_bodies(const PlanRequest& request, const Renderer& renderer,
                             const std::vector<View>& views, const ScalarColouring& colouring,
                             CompositeContext& compositing, const ImageOutput& output,
                             ImageTaskCounters& counters, ImagePool* pool = nullptr);

}  // namespace cinesched
