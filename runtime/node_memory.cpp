#include "runtime/node_memory.hpp"

#include <unistd.h>

#include <algorithm>
#include <fstream>

namespace cinesched {

std::uint64_t node_memory_bytes() {
  double bytes = double(sysconf(_SC_PHYS_PAGES)) * double(sysconf(_SC_PAGE_SIZE));
  std::uint64_t limit = 0;
  // "max" (no limit) does not read as a number.
  if (std::ifstream in("/sys/fs/cgroup/memory.max"); in >> limit && limit > 0) {
    bytes = std::min(bytes, double(limit));
  }
  return std::uint64_t(bytes);
}

std::uint64_t memory_per_rank(const Comm& comm) {
  std::uint64_t mine = node_memory_bytes() / std::uint64_t(comm.ranks_on_node()), least = 0;
  check_mpi(MPI_Allreduce(&mine, &least, 1, MPI_UINT64_T, MPI_MIN, comm.handle()), "MPI_Allreduce");
  return least;
}

}  // namespace cinesched
