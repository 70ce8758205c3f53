#pragma once
/// @brief Proof that every rank sees the same directory, before images are written into it.
///
/// Under no-gather and pipelined every rank writes the images it owns and
/// rank 0 publishes the database: on storage that other nodes cannot see (a
/// node-local /tmp, a burst buffer) the database would name files rank 0
/// cannot see. So each rank writes a probe file into the directory, rank 0
/// reads every rank's back and every rank reads rank 0's; the probes carry
/// a number drawn for this check, so an old probe cannot pass for a new one.
#include <filesystem>

#include "runtime/comm.hpp"

namespace cinesched {

/// Probe files are named `<kSharedProbePrefix><rank>`.
inline constexpr const char* kSharedProbePrefix = ".cinesched-probe-";

/// Collective: returns when every rank of `comm` sees `dir` (absolute, the
/// same text on every rank) as one directory, and throws the same
/// cinesched::Error (bad_input) on every rank otherwise, naming `dir`, the
/// rank and node that could not see the other's probe, and why. Removes
/// the probes either way.
void check_shared_directory(const Comm& comm, const std::filesystem::path& dir);

}  // namespace cinesched
