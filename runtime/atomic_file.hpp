#pragma once
/// @brief Replacing a file so that its name never holds part of it.
///
/// write_file_atomically writes the new contents under a temporary name
/// beside `path` (the same directory, so the same file system, where a
/// rename is atomic), checks every write (a full disk is an error, never a
/// short file that looks written), and renames it over `path`. On any
/// failure the temporary is removed and `path` is as it was.
///
/// When the bytes reach the disk (fsync), stated here once for every caller:
/// - Sync::later: no fsync. For files inside a directory that is published
///   later by one rename, whose publisher syncs every file and the directory
///   first (StagedDatabase::seal, tasks/database_directory.hpp). A crash
///   before that publication loses nothing that was published.
/// - Sync::contents: the temporary is fsynced before the rename, so a crash
///   leaves under `path` the old file or the whole new one, never an empty
///   or short one (file systems may order a rename before the data it names).
///   The rename itself may still be lost; the caller syncs the directory
///   when it publishes (a manifest, a data.csv, a staging directory).
/// - Sync::contents_and_name: also the directory after the rename: the new
///   file is durable under its name when the call returns.
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace cinesched {

enum class Sync { later, contents, contents_and_name };

struct AtomicWrite {
  Sync sync = Sync::contents_and_name;
  /// false: the temporary is `.<name>.tmp` (temporary_name), for a file
  /// only one process writes at a time (a database under its lock): a
  /// temporary a killed run left is replaced, not accumulated. true: a name
  /// of this process alone (`.<name>.tmp-<pid>-<n>`, made exclusively), for
  /// a path nothing locks: two writers each publish a whole file.
  bool unique_temporary = false;
  /// Called after the temporary is complete and just before the rename; a
  /// throw aborts the write (the temporary is removed). For a caller that
  /// checks `path` again after a long write.
  std::function<void()> before_rename;
};

/// Writes `bytes` to `path` atomically (above). The file gets mode 0666
/// under the umask, as any file a program makes. Throws std::runtime_error
/// naming `path` and the system's reason.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                           const AtomicWrite& how = {});

/// The same for a writer that makes the file itself from a path (a library's
/// exporter): `write(tmp)` writes the whole file at `tmp` or throws.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(const std::filesystem::path& tmp)>& write,
                           const AtomicWrite& how = {});

/// Writes `bytes` to `path` under its own name, made at once and then
/// filled, every write checked; not atomic, not synced. For a file whose
/// name is what counts (a marker that must exist from the first instant).
/// Throws std::runtime_error naming `path` and the system's reason.
void write_file_in_place(const std::filesystem::path& path, std::string_view bytes);

/// `.<name>.tmp` beside `path`: the temporary of a write without
/// unique_temporary, which a killed write may leave (layouts that accept
/// such a leftover name it by this function).
std::filesystem::path temporary_name(const std::filesystem::path& path);

/// fsync of a file or directory: its contents or its names made durable.
/// Throws std::runtime_error.
void sync_path(const std::filesystem::path& path);

}  // namespace cinesched
