#pragma once
/// @brief The memory a node has: what a request is sized against before
/// anything is allocated for it.
#include <cstdint>

#include "runtime/comm.hpp"

namespace cinesched {

/// The node's physical memory, or its cgroup's limit (memory.max) if lower.
std::uint64_t node_memory_bytes();

/// node_memory_bytes() over the ranks of `comm` on this rank's node, the
/// least over every rank (collective).
std::uint64_t memory_per_rank(const Comm& comm);

}  // namespace cinesched
