#include "tasks/image_sink.hpp"

#include <stdexcept>

namespace cinesched {
namespace {

class CallbackSink : public ImageSink {
 public:
  CallbackSink(std::function<void(const ImageEvent&)> fn,
               std::function<void(const StepInfo&, bool)> on_outcome)
      : fn_(std::move(fn)), on_outcome_(std::move(on_outcome)) {}
  void begin_step(const StepInfo&, const Comm&, const Logger&) override {}
  void consume(const StepInfo& step, int view, const Image& image) override {
    fn_(ImageEvent{step, view, step.views->at(std::size_t(view)), image});
  }
  void end_step(const StepInfo&, bool, const Comm&, const Logger&) override {}
  void step_outcome(const StepInfo& step, bool succeeded) override {
    if (on_outcome_) on_outcome_(step, succeeded);
  }

 private:
  std::function<void(const ImageEvent&)> fn_;
  std::function<void(const StepInfo&, bool)> on_outcome_;
};

}  // namespace

std::shared_ptr<ImageSink> callback_sink(std::function<void(const ImageEvent&)> fn,
                                         std::function<void(const StepInfo&, bool)> on_outcome) {
  if (!fn) throw std::invalid_argument("callback_sink: the image callback is empty");
  return std::make_shared<CallbackSink>(std::move(fn), std::move(on_outcome));
}

}  // namespace cinesched
