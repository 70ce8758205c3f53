#include "runtime/comm.hpp"

#include "runtime/error.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <thread>

namespace cinesched {

int node_cores() { return int(std::max(1u, std::thread::hardware_concurrency())); }

double cores_per_rank(int ranks_on_node) { return double(node_cores()) / ranks_on_node; }

void check_mpi(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw MpiError(std::string(what) + " failed: " + std::string(text, len));
}

void all_or_none(const Comm& comm, std::string_view what, const std::function<void()>& step) {
  // An Error from a nested agreement keeps its own rank and task; anything
  // else is this rank failing at `what`, of the kind kind_of() says. An
  // Error is agreed here once more all the same: a host's sink may throw
  // one on its rank alone.
  int failed_rank = -1, kind = int(ErrorKind::failed);
  std::string task, message;
  try {
    step();
  } catch (const Error& e) {
    failed_rank = e.rank();
    task = e.task();
    message = e.message();
    kind = int(e.kind());
  } catch (const std::exception& e) {
    failed_rank = comm.rank();
    task = std::string(what);
    message = error_text(e);
    kind = int(kind_of(e));
  }
  int mine = failed_rank < 0 ? comm.size() : comm.rank();
  int first = comm.size();
  check_mpi(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm.handle()), "MPI_Allreduce");
  if (first == comm.size()) return;
  int sent[2] = {failed_rank, kind};
  check_mpi(MPI_Bcast(sent, 2, MPI_INT, first, comm.handle()), "MPI_Bcast");
  task = broadcast_string(comm, task, first);
  throw Error(AgreedOnEveryRank{}, sent[0], std::move(task), broadcast_string(comm, message, first),
              ErrorKind(sent[1]));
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
  // The duplicate inherits the host's error handler (by default
  // MPI_ERRORS_ARE_FATAL, which ends the job before check_mpi sees a code);
  // on our own communicators an MPI error is returned and becomes an
  // exception that names the call.
  check_mpi(MPI_Comm_set_errhandler(*owned, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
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
