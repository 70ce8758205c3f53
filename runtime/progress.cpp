#include "runtime/progress.hpp"

#include "runtime/log.hpp"

namespace cinesched {

ProgressLogger::ProgressLogger(std::size_t total, std::string what, Logger log,
                               std::chrono::milliseconds every)
    : total_(total),
      what_(std::move(what)),
      log_(or_silent(std::move(log))),
      every_(every),
      last_(std::chrono::steady_clock::now()) {}

void ProgressLogger::on_task_end(const TaskView& view) {
  std::size_t done = ++done_;
  auto now = std::chrono::steady_clock::now();
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock || now - last_ < every_) return;
  last_ = now;
  log_->info("{}: {}/{} tasks done ({:.0f}%), last {} at {:.1f} s", what_, done, total_,
             100.0 * double(done) / double(total_ ? total_ : 1), view.task.name, view.end_seconds);
}

}  // namespace cinesched
