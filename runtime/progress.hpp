#pragma once
/// @brief ProgressLogger: an Observer that logs how far a long run is, at most every few seconds.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

#include <cinesched/runtime/logger.hpp>
#include <cinesched/runtime/observer.hpp>

namespace cinesched {

class ProgressLogger : public Observer {
 public:
  /// `total`: tasks this rank will run; `what` names the run in the message,
  /// written to `log`.
  ProgressLogger(std::size_t total, std::string what, Logger log,
                 std::chrono::milliseconds every = std::chrono::seconds(2));
  void on_task_end(const TaskView& view) override;

 private:
  std::size_t total_;
  std::string what_;
  Logger log_;
  std::chrono::milliseconds every_;
  std::atomic<std::size_t> done_{0};
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace cinesched
