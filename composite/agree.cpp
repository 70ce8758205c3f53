#include "composite/agree.hpp"

#include <mpi.h>

#include <stdexcept>

#include "runtime/error.hpp"

namespace cinesched {

void agree(const Comm& comm, const std::string& error, const Signature& signature,
           std::string_view what) {
  // max(h) == h and max(~h) == ~h on every rank iff all h are equal.
  std::uint64_t local[3] = {error.empty() ? 0u : 1u, signature.value(), ~signature.value()};
  std::uint64_t global[3] = {0, 0, 0};
  check_mpi(MPI_Allreduce(local, global, 3, MPI_UINT64_T, MPI_MAX, comm.handle()), "MPI_Allreduce");
  if (!error.empty()) throw CollectiveError(error);
  if (global[0] != 0) {
    throw CollectiveError(std::string(what) + ": another rank rejected its arguments");
  }
  if (global[1] != local[1] || global[2] != local[2]) {
    throw CollectiveError(std::string(what) +
                          ": arguments differ between ranks (image count, type, size, "
                          "owners, root or algorithm)");
  }
}

}  // namespace cinesched
