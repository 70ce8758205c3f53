#include "runtime/kind_times.hpp"

namespace cinesched {

void KindTimes::on_task_end(const TaskView& view) {
  std::lock_guard lock(mutex_);
  seconds_[view.task.kind] += view.end_seconds - view.start_seconds;
}

double KindTimes::seconds_of(const std::string& kind) const {
  std::lock_guard lock(mutex_);
  auto it = seconds_.find(kind);
  return it == seconds_.end() ? 0.0 : it->second;
}

void KindTimes::reset() {
  std::lock_guard lock(mutex_);
  seconds_.clear();
}

}  // namespace cinesched
