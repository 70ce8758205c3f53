#pragma once
/// @brief KindTimes: an Observer that sums the busy seconds of each task kind.
///
/// What a long-lived executor reports per run without keeping every task's
/// record (TraceRecorder does that): reset it before a run, read it after.
#include <map>
#include <mutex>
#include <string>

#include "runtime/observer.hpp"

namespace cinesched {

class KindTimes : public Observer {
 public:
  void on_task_end(const TaskView& view) override;
  /// Seconds spent in tasks of `kind` on this rank since the last reset.
  double seconds_of(const std::string& kind) const;
  void reset();

 private:
  mutable std::mutex mutex_;
  std::map<std::string, double, std::less<>> seconds_;
};

}  // namespace cinesched
