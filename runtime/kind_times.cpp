#include "runtime/kind_times.hpp"

#include <algorithm>

namespace cinesched {

void KindTimes::on_task_end(const TaskView& view) {
  const double wall = view.end_seconds - view.start_seconds;
  std::lock_guard lock(mutex_);
  Sums& sums = seconds_[view.task.kind];
  sums.wall += wall;
  // The two clocks are read a few instructions apart: never report more
  // time on a core than the task took.
  sums.cpu += std::clamp(view.cpu_seconds, 0.0, wall);
}

const KindTimes::Sums* KindTimes::find(const std::string& kind) const {
  auto it = seconds_.find(kind);
  return it == seconds_.end() ? nullptr : &it->second;
}

double KindTimes::seconds_of(const std::string& kind) const {
  std::lock_guard lock(mutex_);
  const Sums* sums = find(kind);
  return sums ? sums->wall : 0.0;
}

double KindTimes::cpu_seconds_of(const std::string& kind) const {
  std::lock_guard lock(mutex_);
  const Sums* sums = find(kind);
  return sums ? sums->cpu : 0.0;
}

void KindTimes::reset() {
  std::lock_guard lock(mutex_);
  seconds_.clear();
}

}  // namespace cinesched
