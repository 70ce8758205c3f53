#pragma once
/// @brief ImageSink: where a Session's final images go.
///
/// Threading: consume() runs on the rank that owns the image (one rank per
/// image; which one is the policy's choice), on one of the Session's worker
/// threads, and may run concurrently for different images of a step. The
/// Image is valid only during the call. begin_step() and end_step() run on
/// the calling thread of every rank, in step order, and may be collective
/// over the Session's communicator. Any of them may throw: the step then
/// fails with a cinesched::Error on every rank, and the sink must stay
/// usable for the next step.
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
};

/// What an in-memory sink receives for each image.
struct ImageEvent {
  const StepInfo& step;
  int view;            // index into step.views
  const View& camera;  // its camera, phi and theta
  const Image& image;  // valid during the call only
};

/// Calls `fn` for every image on its owner rank (threading as above: make
/// `fn` safe to call concurrently).
std::shared_ptr<ImageSink> callback_sink(std::function<void(const ImageEvent&)> fn);

}  // namespace cinesched
