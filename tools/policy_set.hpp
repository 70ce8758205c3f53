#pragma once
/// @brief PolicySet: `render --policy all`'s output, one database of a database per policy.
///
/// The set is staged and sealed as a whole like any database
/// (tasks/database_directory.hpp, the policies layout): its policies'
/// databases and speedup.csv appear together, or not at all.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "policies/policy.hpp"
#include "runtime/comm.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/job.hpp"

namespace cinesched {

/// Where the set is sealed and where its databases are written meanwhile.
/// Rank 0 holds the staging.
struct PolicySet {
  std::filesystem::path out;                // where it is sealed
  std::filesystem::path dir;                // where its databases are written, on every rank
  bool complete = false;                    // --resume: `out` holds this job's databases already
  std::unique_ptr<StagedDatabase> staging;  // rank 0
};

/// Stages the set at `out` (collective; rank 0 holds the OutputLock of
/// `out`). With `resume`, a set complete for `job` and `chosen` is kept as
/// it is, and a killed run's staging of it is taken over with the
/// databases it completed; inside it, each database's own leftovers are put
/// right, as a run into `out` itself would.
PolicySet stage_policy_set(const Comm& comm, const std::filesystem::path& out, const Job& job,
                           const std::vector<const Policy*>& chosen, bool resume);

/// Writes speedup.csv (rank 0's text) into the staged set and swaps it into
/// place (collective).
void seal_policy_set(const Comm& comm, PolicySet& set, const std::string& speedup_csv);

}  // namespace cinesched
