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
  /// Wall seconds spent in tasks of `kind` on this rank since the last reset.
  double seconds_of(const std::string& kind) const;
  /// Of those, the seconds their threads ran on a core (TaskView::cpu_seconds):
  /// seconds_of - cpu_seconds_of is the time they waited for one.
  double cpu_seconds_of(const std::string& kind) const;
  void reset();

 private:
  struct Sums {
    double wall = 0, cpu = 0;
  };
  const Sums* find(const std::string& kind) const;

  mutable std::mutex mutex_;
  std::map<std::string, Sums, std::less<>> seconds_;
};

}  // namespace cinesched
