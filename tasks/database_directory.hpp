#pragma once
/// @brief How a database reaches its path without ever losing the one there.
///
/// Rules, for a database directory `target`:
/// - Only what this program wrote is ever replaced: `target` must be absent,
///   an empty directory, or a sealed database: a `.cinesched-database`
///   manifest naming this program and either format 1 and exactly the files
///   present, or format 2 and the time_steps layout, whose every file and
///   directory present has a name of that layout (tasks/time_step_database.hpp).
///   Anything else is refused.
/// - One run per `target` at a time: an exclusive flock on `<target>.lock`.
/// - A run writes into its own staging directory `<target>.partial-<pid>-XXXXXX`
///   (made as mkdir makes any directory: the umask decides who may read the
///   sealed database), marked as ours, and only such directories are ever removed.
/// - Sealing writes the manifest last, then swaps the staging directory and
///   `target` in one rename (RENAME_EXCHANGE), then removes the old one: at
///   every instant `target` holds a complete database. Where the file system
///   cannot exchange, the old database is renamed aside first, and the next
///   run puts back whichever complete database a kill left outside `target`.
///
/// These are local file operations: callers run them on one rank.
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/atomic_file.hpp"

namespace cinesched {

/// File names inside a database that mark it as this program's.
inline constexpr const char* kDatabaseManifest = ".cinesched-database";
inline constexpr const char* kStagingMarker = ".cinesched-staging";
/// In a staging directory: the job it is being written for (a JSON object,
/// tasks/resume.hpp), which a resumed run matches. Sealing moves it into
/// the manifest's "job".
inline constexpr const char* kStagingJob = ".cinesched-job";

/// What a sealed database's manifest describes: a list of its files, the
/// time_steps layout, or a directory of databases (one per policy, each
/// listed_files) and files beside them (`render --policy all`).
enum class SealedLayout { listed_files, time_steps, policies };

/// Why `target` may not receive a database of `layout`, or "" (see the rules
/// above). A policies database and the other two are different kinds, and
/// neither replaces the other; listed_files and time_steps replace each
/// other. Something beside `target` named `<target>.partial...` that is not
/// a staging directory of ours is refused too, never taken for one.
std::string database_replace_problem(const std::filesystem::path& target,
                                     SealedLayout layout = SealedLayout::listed_files);

/// Thrown when another process holds the lock of the same output.
class OutputBusy : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// An exclusive lock on `<target>.lock` (its parent made if missing), held
/// for the object's lifetime; the lock file is removed again on release. Throws OutputBusy naming
/// the holder's pid if another process holds it, std::runtime_error if the file cannot be made.
class OutputLock {
 public:
  explicit OutputLock(const std::filesystem::path& target);
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

/// What a killed run for `target` left beside it, put right: a complete
/// database missing from `target` is moved back, every other staging
/// directory of ours removed but `spare` (one a resumed run continues).
/// Call with the OutputLock held. Returns what it did, one line per action,
/// for the log.
std::vector<std::string> recover_interrupted(const std::filesystem::path& target,
                                             const std::filesystem::path& spare = {});

/// The staging directory a killed run left for `target` while writing the
/// job `job` (kStagingJob), the one holding the most files if there are
/// several, or "" if there is none. Call with the OutputLock held.
std::filesystem::path find_interrupted(const std::filesystem::path& target, const std::string& job);

/// The layout of the sealed database of ours at `dir`, or none if `dir` is
/// not one (absent, empty, or refused by database_replace_problem).
std::optional<SealedLayout> sealed_layout(const std::filesystem::path& dir);

/// The job recorded in the manifest of the sealed database `dir`, "" if it
/// has none (a database written without one, or before version 0.3).
std::string sealed_job(const std::filesystem::path& dir);

/// A new database for `target`, staged beside it until sealed; removed on
/// destruction unless sealed. Construct with the OutputLock held. `job`
/// (a JSON object, may be empty) is recorded for find_interrupted and the
/// manifest. `adopt`, a directory find_interrupted returned, is taken over
/// whole (one rename) with the files a killed run completed in it; its
/// temporary files are removed, and it is kept if never sealed.
class StagedDatabase {
 public:
  explicit StagedDatabase(const std::filesystem::path& target, const std::string& job = {},
                          const std::filesystem::path& adopt = {});
  ~StagedDatabase();
  StagedDatabase(const StagedDatabase&) = delete;
  StagedDatabase& operator=(const StagedDatabase&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  /// Writes the manifest (listed_files: of the files present; time_steps:
  /// of that layout; policies: of the sealed databases and the files
  /// present) and moves the database to `target`, replacing the one there
  /// (checked again) atomically.
  void seal(SealedLayout layout = SealedLayout::listed_files);

 private:
  std::filesystem::path target_;
  std::string job_;
  std::filesystem::path dir_;
  bool sealed_ = false;
  bool adopted_ = false;
};

/// Files this program writes beside its databases (speedup.csv) are listed
/// in `<dir>/.cinesched-files`; only listed files are ever overwritten.
inline constexpr const char* kOwnedFilesList = ".cinesched-files";

/// Why `file` may not be written, or "": it must be absent or listed as ours.
std::string owned_file_problem(const std::filesystem::path& file);
/// Writes `file` atomically (runtime/atomic_file.hpp, synced) and lists it as ours.
void write_owned_file(const std::filesystem::path& file, const std::string& text);

/// True if `path` is `dir` or lies inside it (both made absolute and normal).
bool path_within(const std::filesystem::path& path, const std::filesystem::path& dir);

}  // namespace cinesched
