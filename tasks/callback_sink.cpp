#include "tasks/image_sink.hpp"

namespace cinesched {
namespace {

class CallbackSink : public ImageSink {
 public:
  explicit CallbackSink(std::function<void(const ImageEvent&)> fn) : fn_(std::move(fn)) {}
  void begin_step(const StepInfo&, const Comm&, const Logger&) override {}
  void consume(const StepInfo& step, int view, const Image& image) override {
    fn_(ImageEvent{step, view, step.views->at(std::size_t(view)), image});
  }
  void end_step(const StepInfo&, bool, const Comm&, const Logger&) override {}

 private:
  std::function<void(const ImageEvent&)> fn_;
};

}  // namespace

std::shared_ptr<ImageSink> callback_sink(std::function<void(const ImageEvent&)> fn) {
  return std::make_shared<CallbackSink>(std::move(fn));
}

}  // namespace cinesched
