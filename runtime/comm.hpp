#pragma once
/// @brief Comm: a thin, non-owning view of the caller's MPI communicator.
///
/// The runtime never names MPI_COMM_WORLD: whoever embeds cinesched hands in
/// the communicator its ranks share, and subsystems that need private message
/// space take a duplicate (`Comm::duplicate`), so their tags never collide
/// with the caller's traffic.
#include <mpi.h>

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

namespace cinesched {

/// This node's cores as the operating system counts them, at least 1.
int node_cores();

/// The cores of this node that each of its `ranks_on_node` ranks has: what
/// replay needs to tell a task's work from its time on a shared core.
double cores_per_rank(int ranks_on_node);

class Comm {
 public:
  /// Views `comm` without taking ownership.
  explicit Comm(MPI_Comm comm);

  /// A duplicate of this communicator, freed when the last copy goes away,
  /// whose MPI errors are returned (and thrown by check_mpi), not fatal.
  Comm duplicate() const;

  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm handle() const { return comm_; }

  /// Number of ranks of this communicator that share this rank's node.
  int ranks_on_node() const;

  void barrier() const;
  /// Ends every rank of the job: used when one rank fails so that nobody hangs.
  [[noreturn]] void abort(int code) const;

 private:
  MPI_Comm comm_;
  int rank_ = 0;
  int size_ = 1;
  std::shared_ptr<MPI_Comm> owned_;  // set for duplicates only
};

/// Runs `step` on this rank, then agrees with every rank of `comm`
/// (collective): if it threw anywhere, every rank throws the same
/// cinesched::Error (runtime/error.hpp) with the first failing rank, `what`
/// as the task, that rank's message and kind_of() its exception, so no rank
/// is left waiting in a later collective. An Error that `step` itself threw
/// (from a nested agreement) keeps its rank, task and kind. A collective
/// inside `step` is safe only where nothing before it throws on one rank.
void all_or_none(const Comm& comm, std::string_view what, const std::function<void()>& step);

/// Rank `root`'s `text`, returned on every rank of `comm` (collective).
std::string broadcast_string(const Comm& comm, std::string text, int root = 0);

/// An MPI call that did not succeed: local, like every exception but Error
/// (runtime/error.hpp), and one that may not be agreed on the communicator
/// that failed. The Session, and Python's study(), end the job when one
/// reaches them (runtime/error.hpp).
class MpiError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws MpiError naming `what` and MPI's error string when `rc` is not MPI_SUCCESS.
void check_mpi(int rc, const char* what);

}  // namespace cinesched
