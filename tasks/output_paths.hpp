#pragma once
/// @brief Collective checks that rank 0 can write where a run will write.
///
/// Each answers with the same text on every rank, "" when the path will
/// do, so that every rank refuses bad input together before any work.
#include <filesystem>
#include <string>
#include <vector>

#include "runtime/comm.hpp"
#include "tasks/database_directory.hpp"

namespace cinesched {

/// Why rank 0 could not write each database directory of `dbs` (its parent
/// cannot be made or written, or it holds something other than an empty
/// directory or a database of `layout` this program wrote:
/// database_replace_problem), or ""; the same answer on every rank (collective).
std::string database_dir_problem(const Comm& comm, const std::vector<std::filesystem::path>& dbs,
                                 SealedLayout layout = SealedLayout::listed_files);

/// `dir` made absolute and normal, without a trailing separator: the path
/// the database really takes (its staging directory is a sibling).
std::filesystem::path database_path(const std::filesystem::path& dir);

/// Why rank 0 could not create or write in `dir`, or "" (collective).
std::string writable_dir_problem(const Comm& comm, const std::filesystem::path& dir);

/// Why rank 0 could not write the file `file`, or "" (collective): an
/// existing file need only be writable itself (a trace of an earlier run,
/// /dev/null), a new one needs a directory it can be made in.
std::string writable_file_problem(const Comm& comm, const std::filesystem::path& file);

}  // namespace cinesched
