#pragma once
/// @brief Error: a failure as every rank sees it, the one exception type a
/// host catches.
///
/// What a host catches. The collective entry points (the Session's
/// constructor, prepare() and render(), session/session.hpp; in Python the
/// Session, replay() and study()) let only cinesched::Error out, and throw
/// it on every rank of their communicator together, with the same fields:
///   kind()     bad_input: the caller's to fix (a check refused the input, a
///              plan or budget it cannot fit, a file that cannot be read);
///              out_of_memory: an allocation failed while the step ran;
///              failed: the input was fine but something failed while
///              running (a task, a sink, a write).
///   rank()     the lowest rank that failed; when every rank refused the
///              same input, rank 0. A call on one process alone (Python's
///              replay) is a communicator of one: rank 0.
///   task()     what that rank was doing, in the host's terms ("" if none).
///   message()  why, in that rank's words; what() is "rank R, task 'T': why".
/// So every rank catches it at the same point, and may go on to its next
/// collective (the next step, a close) without asking the others.
///
/// Agreed and local. Below the boundary a failure starts as any other
/// exception (std::invalid_argument, PlanError, BudgetError, OutOfMemory, a
/// file's error...): raised on this rank alone and not yet agreed, whatever
/// its type. Only an agreement turns it into an Error: all_or_none
/// (runtime/comm.hpp), the Executor's before each collective, the Session's
/// check of the step's shape. Error's constructor takes AgreedOnEveryRank,
/// that agreement's claim, so that code which catches an Error may go on to
/// a collective with no check, and code which catches anything else must
/// agree first (all_or_none). Where it is agreed, kind_of() decides a local
/// exception's kind, in this one place.
///
/// Not agreed, by necessity: an MPI call that fails on the library's own
/// communicators (check_mpi, runtime/comm.hpp: the communicator it would be
/// agreed on is what failed) and a collective task that fails while its
/// peers are inside its messages: both end the job (MPI_Abort) after rank
/// and message are printed, rather than leave a peer waiting
/// (runtime/executor.hpp; the Session and Python's study() for the first).
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cinesched {

/// Why a step failed (see above). The CLI exits 2 for bad_input, else 3.
enum class ErrorKind { bad_input, failed, out_of_memory };

/// "bad_input", "failed" or "out_of_memory" (Python's Error.kind).
std::string_view to_string(ErrorKind kind);

/// Marks a local exception that is not a std::invalid_argument as the
/// caller's input (BudgetError, PlanError, MeshFileError): kind_of() makes
/// it bad_input when it is agreed.
class BadInput {
 public:
  virtual ~BadInput() = default;
};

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

/// The kind a local exception is once agreed: an Error's own; bad_input for
/// std::invalid_argument and BadInput; out_of_memory for std::bad_alloc;
/// failed for anything else.
ErrorKind kind_of(const std::exception& e);

/// An agreement's claim that every rank of its communicator throws the
/// Error it constructs, together, with the same fields.
struct AgreedOnEveryRank {
  explicit AgreedOnEveryRank() = default;
};

class Error : public std::runtime_error {
 public:
  /// `rank` failed in `task` (empty when no task was running) with `message`;
  /// made by an agreement only (see above).
  Error(AgreedOnEveryRank, int rank, std::string task, std::string message,
        ErrorKind kind = ErrorKind::failed);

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
