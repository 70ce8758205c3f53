#include "tools/progress_line.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace cinesched {

ProgressLine::ProgressLine(std::FILE* stream, bool enabled)
    : stream_(stream),
      enabled_(enabled),
      tty_(enabled && ::isatty(::fileno(stream)) == 1),
      every_(tty_ ? std::chrono::seconds(1) : std::chrono::seconds(10)) {}

ProgressLine::~ProgressLine() {
  std::lock_guard lock(mutex_);
  // Leave the cursor on a fresh line for whatever the program prints next.
  if (enabled_ && tty_ && shown_) std::fputc('\n', stream_);
}

void ProgressLine::show(const std::string& text) {
  if (tty_) {
    // \r then "erase to end of line": a shorter line leaves no tail behind.
    std::fprintf(stream_, "\r%s\x1b[K", text.c_str());
  } else {
    std::fprintf(stream_, "%s\n", text.c_str());
  }
  std::fflush(stream_);
  shown_ = tty_;
}

void ProgressLine::finish(const std::string& text) {
  std::lock_guard lock(mutex_);
  if (!enabled_) return;
  show(text);
  if (tty_) std::fputc('\n', stream_);
  std::fflush(stream_);
  shown_ = false;
  // The next update shows at once rather than waiting out the interval.
  last_ = {};
}

std::string format_duration(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  if (s >= 3600) return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{}:{:02}", s / 60, s % 60);
}

}  // namespace cinesched
