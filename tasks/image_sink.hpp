#pragma once
/// @brief ImageSink: where a Session's final images go.
///
/// A step's protocol, on every rank: begin_step, then consume() for each
/// image this rank owns, then end_step (commit, or abort when the step
/// failed), then step_outcome, once the step's outcome is the same on every
/// rank. Images a sink consumed are final only when step_outcome says the
/// step succeeded: a step can still fail after them (another rank's task,
/// another sink's commit).
///
/// Threading: consume() runs on the rank that owns the image (one rank per
/// image; which one is the policy's choice), on one of the Session's worker
/// threads (or the calling thread, when a rank has no worker), and may run
/// concurrently for different images of a step. The Image is valid only
/// during the call. begin_step(), end_step() and step_outcome() run on the
/// calling thread of every rank, in step order; begin_step() and end_step()
/// may be collective over the Session's communicator. Any of them may throw:
/// the step then fails with a cinesched::Error on every rank, and the sink
/// must stay usable for the next step.
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <cinesched/render/camera.hpp>
#include <cinesched/render/image.hpp>
#include <cinesched/runtime/comm.hpp>
#include <cinesched/runtime/logger.hpp>

namespace cinesched {

/// The step an image belongs to.
struct StepInfo {
  double time = 0;
  std::int64_t cycle = 0;
  std::int64_t index = 0;                    // 0 for the Session's first step, then 1, 2, ...
  const std::vector<View>* views = nullptr;  // this step's views, by view index
  ImageType type = ImageType::static_color;
};

class ImageSink {
 public:
  virtual ~ImageSink() = default;
  /// Before the step's tasks run, on every rank (collective).
  virtual void begin_step(const StepInfo& step, const Comm& comm, const Logger& log) = 0;
  /// One final image, `view` indexing step.views (see the threading above).
  virtual void consume(const StepInfo& step, int view, const Image& image) = 0;
  /// After every image of the step was consumed everywhere (collective);
  /// `succeeded` is false when the step failed and its images are incomplete.
  virtual void end_step(const StepInfo& step, bool succeeded, const Comm& comm,
                        const Logger& log) = 0;
  /// The step's outcome, the same on every rank: true once every sink
  /// committed it everywhere, false if it failed anywhere (not collective).
  virtual void step_outcome(const StepInfo& step, bool succeeded) {
    (void)step;
    (void)succeeded;
  }
};

/// What an in-memory sink receives for each image.
struct ImageEvent {
  const StepInfo& step;
  int view;            // index into step.views
  const View& camera;  // its camera, phi and theta
  const Image& image;  // valid during the call only
};

/// Calls `fn` for every image on its owner rank as soon as it is composited
/// (threading as above: make `fn` safe to call concurrently), and
/// `on_outcome(step, succeeded)` on every rank once the step's outcome is
/// known: images of a step that then failed are to be dropped.
std::shared_ptr<ImageSink> callback_sink(
    std::function<void(const ImageEvent&)> fn,
    std::function<void(const StepInfo&, bool succeeded)> on_outcome = {});

}  // namespace cinesched
