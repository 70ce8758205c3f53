#include "tasks/shared_directory.hpp"

#include <fmt/format.h>
#include <mpi.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <stdexcept>

namespace cinesched {
namespace fs = std::filesystem;
namespace {

std::string node_name() {
  char name[MPI_MAX_PROCESSOR_NAME] = {};
  int length = 0;
  if (MPI_Get_processor_name(name, &length) != MPI_SUCCESS) return "?";
  return std::string(name, std::size_t(length));
}

fs::path probe_of(const fs::path& dir, int rank) {
  return dir / (kSharedProbePrefix + std::to_string(rank));
}

std::string probe_text(std::uint64_t nonce, int rank) {
  return fmt::format("cinesched probe {:016x} rank {}\n", nonce, rank);
}

// What the probe of `rank` in `dir` says, or why it cannot be read.
std::string read_probe(const fs::path& dir, int rank, std::string& why) {
  std::ifstream in(probe_of(dir, rank));
  if (!in) {
    why = std::strerror(errno);
    return {};
  }
  return {std::istreambuf_iterator<char>(in), {}};
}

std::string not_shared(const fs::path& dir, int reader, const std::string& reader_node, int writer,
                       const std::string& writer_node, const std::string& why) {
  return fmt::format(
      "'{}' is not one directory for every rank: rank {} (on {}) cannot read the probe rank {} "
      "(on {}) wrote there ({}). Every rank writes the images it owns into it, so the output "
      "must be on a file system all ranks see (not node-local storage such as /tmp)",
      dir.string(), reader, reader_node, writer, writer_node, why);
}

}  // namespace

void check_shared_directory(const Comm& comm, const fs::path& dir) {
  std::uint64_t nonce = 0;
  if (comm.rank() == 0) nonce = std::random_device{}() * 0x100000000ull + std::random_device{}();
  check_mpi(MPI_Bcast(&nonce, 1, MPI_UINT64_T, 0, comm.handle()), "MPI_Bcast");
  const std::string me = node_name();
  const std::string root_node = broadcast_string(comm, me);
  std::vector<char> names;  // every rank's node, on rank 0
  {
    const int mine = int(me.size()) + 1;
    std::vector<int> sizes(std::size_t(comm.size()));
    check_mpi(MPI_Gather(&mine, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, comm.handle()),
              "MPI_Gather");
    std::vector<int> offsets(sizes.size(), 0);
    for (std::size_t r = 1; r < sizes.size(); ++r) offsets[r] = offsets[r - 1] + sizes[r - 1];
    if (comm.rank() == 0) names.resize(std::size_t(offsets.back() + sizes.back()));
    check_mpi(MPI_Gatherv(me.c_str(), mine, MPI_CHAR, names.data(), sizes.data(), offsets.data(),
                          MPI_CHAR, 0, comm.handle()),
              "MPI_Gatherv");
  }
  auto node_of = [&](int rank) {
    const char* p = names.data();
    for (int r = 0; r < rank; ++r) p += std::strlen(p) + 1;
    return std::string(p);
  };

  const fs::path mine = probe_of(dir, comm.rank());
  bool wrote = false;
  try {
    all_or_none(comm, "checking that every rank sees the output directory", [&] {
      {
        std::ofstream out(mine, std::ios::trunc);
        out << probe_text(nonce, comm.rank());
        if (!out.flush()) {
          throw std::invalid_argument(fmt::format(
              "rank {} (on {}) cannot write in '{}' ({}): every rank writes the images it owns "
              "there, so the output must be on a file system all ranks see (not node-local "
              "storage such as /tmp)",
              comm.rank(), me, dir.string(), std::strerror(errno)));
        }
      }
      wrote = true;
    });
    all_or_none(comm, "checking that every rank sees the output directory", [&] {
      std::string why;
      if (comm.rank() == 0) {
        for (int r = 1; r < comm.size(); ++r) {
          if (read_probe(dir, r, why) != probe_text(nonce, r)) {
            if (why.empty()) why = "it holds something else";
            throw std::invalid_argument(not_shared(dir, 0, me, r, node_of(r), why));
          }
        }
      } else if (read_probe(dir, 0, why) != probe_text(nonce, 0)) {
        if (why.empty()) why = "it holds something else";
        throw std::invalid_argument(not_shared(dir, comm.rank(), me, 0, root_node, why));
      }
    });
  } catch (...) {
    std::error_code ec;
    if (wrote) fs::remove(mine, ec);
    throw;
  }
  std::error_code ec;
  fs::remove(mine, ec);
}

}  // namespace cinesched
