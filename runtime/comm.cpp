#include "runtime/comm.hpp"

#include <stdexcept>
#include <string>

namespace cinesched {

void check_mpi(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw std::runtime_error(std::string(what) + " failed: " + std::string(text, len));
}

void all_or_none(const Comm& comm, std::string_view what, const std::function<void()>& step) {
  std::string error;
  try {
    step();
  } catch (const std::exception& e) {
    error = e.what();
  }
  int mine = error.empty() ? comm.size() : comm.rank();
  int first = comm.size();
  check_mpi(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm.handle()), "MPI_Allreduce");
  if (first == comm.size()) return;
  // Only a failure pays for this broadcast.
  const std::string first_error = broadcast_string(comm, error, first);
  if (!error.empty()) throw CollectiveError(error);
  throw CollectiveError(std::string(what) + " failed on rank " + std::to_string(first) + ": " +
                        first_error);
}

Comm::Comm(MPI_Comm comm) : comm_(comm) {
  check_mpi(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
  check_mpi(MPI_Comm_size(comm_, &size_), "MPI_Comm_size");
}

Comm Comm::duplicate() const {
  auto owned = std::shared_ptr<MPI_Comm>(new MPI_Comm(MPI_COMM_NULL), [](MPI_Comm* c) {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized && *c != MPI_COMM_NULL) MPI_Comm_free(c);
    delete c;
  });
  check_mpi(MPI_Comm_dup(comm_, owned.get()), "MPI_Comm_dup");
  Comm dup(*owned);
  dup.owned_ = std::move(owned);
  return dup;
}

int Comm::ranks_on_node() const {
  MPI_Comm node = MPI_COMM_NULL;
  check_mpi(MPI_Comm_split_type(comm_, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node),
            "MPI_Comm_split_type");
  int n = 1;
  MPI_Comm_size(node, &n);
  MPI_Comm_free(&node);
  return n;
}

void Comm::barrier() const { check_mpi(MPI_Barrier(comm_), "MPI_Barrier"); }

void Comm::abort(int code) const {
  MPI_Abort(comm_, code);
  std::abort();  // MPI_Abort does not return; this keeps [[noreturn]] honest
}

std::string broadcast_string(const Comm& comm, std::string text, int root) {
  int length = int(text.size());
  check_mpi(MPI_Bcast(&length, 1, MPI_INT, root, comm.handle()), "MPI_Bcast");
  text.resize(std::size_t(length));
  check_mpi(MPI_Bcast(text.data(), length, MPI_CHAR, root, comm.handle()), "MPI_Bcast");
  return text;
}

}  // namespace cinesched
