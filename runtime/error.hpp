#pragma once
/// @brief Error: a step that failed on some rank, as every rank sees it.
///
/// Thrown on every rank of the communicator together, with the same rank,
/// task and message, so that each rank can catch it and carry on.
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

namespace cinesched {

/// Why a step failed: its input (checks that refused it, a budget it cannot
/// fit: the caller's to fix, exit code 2 in the CLI), or while it ran.
enum class ErrorKind { bad_input, failed };

/// What a collective task body may throw without leaving a peer inside the
/// collective's communication: thrown by every rank together (an argument
/// check all ranks ran, composite/agree.hpp), or by one rank once its own
/// messages of the collective completed. The Executor then ends the run
/// like a failed local task, with an Error on every rank; anything else a
/// collective throws aborts the job (runtime/executor.hpp).
class CollectiveError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// A failed allocation that says what it was for ("out of memory allocating
/// 2 GiB for a 16384x16384 static image"): still a std::bad_alloc.
class OutOfMemory : public std::bad_alloc {
 public:
  explicit OutOfMemory(std::string what)
      : what_(std::make_shared<const std::string>(std::move(what))) {}
  const char* what() const noexcept override { return what_->c_str(); }

 private:
  std::shared_ptr<const std::string> what_;  // shared: copying an exception must not throw
};

/// `e`'s message for an Error: a bare std::bad_alloc as "out of memory".
std::string error_text(const std::exception& e);

class Error : public std::runtime_error {
 public:
  /// `rank` failed in `task` (empty when no task was running) with `message`.
  Error(int rank, std::string task, std::string message, ErrorKind kind = ErrorKind::failed);

  int rank() const { return rank_; }
  const std::string& task() const { return task_; }
  const std::string& message() const { return message_; }
  ErrorKind kind() const { return kind_; }

 private:
  int rank_;
  ErrorKind kind_;
  std::string task_;
  std::string message_;
};

}  // namespace cinesched
