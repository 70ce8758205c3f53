#pragma once
/// @brief ProgressLine: one status line on a terminal, redrawn at most once a second.
///
/// On a terminal the line is rewritten in place (carriage return, erase to
/// the end of the line); when the stream is not a terminal (a log file, CI)
/// there are no control codes: each update is a line of its own, and rarer,
/// so a log gets a line every ten seconds rather than a screenful.
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

namespace cinesched {

class ProgressLine {
 public:
  /// Writes to `stream`; `enabled` = false makes every call a no-op (ranks
  /// other than 0, --log-level off).
  ProgressLine(std::FILE* stream, bool enabled);
  ~ProgressLine();
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  /// Shows `text` if the last update is old enough (thread-safe; the text is
  /// only made when shown, hence the callback).
  template <class MakeText>
  void update(MakeText make_text) {
    std::lock_guard lock(mutex_);
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (last_ != std::chrono::steady_clock::time_point{} && now - last_ < every_) return;
    show(make_text());
    last_ = now;
  }
  /// Shows `text` now and ends the line: later output starts on a fresh one.
  void finish(const std::string& text);

 private:
  void show(const std::string& text);

  std::FILE* stream_;
  bool enabled_;
  bool tty_;
  std::chrono::steady_clock::duration every_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_{};
  bool shown_ = false;  // a line is on screen and not yet ended
};

/// "1:02:03", "2:03" or "0:05": a duration for a progress line.
std::string format_duration(double seconds);

}  // namespace cinesched
