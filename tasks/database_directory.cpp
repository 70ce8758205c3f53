#include "tasks/database_directory.hpp"

#include <fcntl.h>
#include <stdio.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <string_view>

#include "tasks/time_step_database.hpp"

namespace cinesched {
namespace fs = std::filesystem;
namespace {

// Format 1 lists every file of the database (one image set, rewritten
// whole); format 2 names a layout whose files follow from its rules
// (time_step_database.hpp), so the manifest stays the same as it grows.
// Format 3 is a directory of such databases, one per policy, with files
// beside them (render --policy all).
constexpr int kFormatVersion = 1;
constexpr int kTimeStepsFormat = 2;
constexpr int kPoliciesFormat = 3;
constexpr const char* kPoliciesLayout = "policies";
constexpr const char* kProgram = "cinesched";

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

std::string errno_text() { return std::strerror(errno); }

// The directory `path` is in: "." for a relative name with no directory
// part ("db.cdb"), whose parent_path() is empty.
fs::path directory_of(const fs::path& path) {
  return path.has_parent_path() ? path.parent_path() : fs::path(".");
}

// The sorted names in `dir`; throws if it holds anything but regular files.
std::set<std::string> file_names(const fs::path& dir) {
  std::set<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.is_symlink()) {
      throw std::runtime_error(quoted(e.path()) + " is not a regular file");
    }
    names.insert(e.path().filename().string());
  }
  return names;
}

std::string not_a_sealed_database(const fs::path& dir);

// Why `dir`, whose manifest names the policies layout with `databases`
// and `files`, does not hold exactly those, or "".
std::string policies_layout_problem(const fs::path& dir, const nlohmann::json& databases,
                                    const nlohmann::json& files) {
  std::set<std::string> listed_dbs, listed_files{kDatabaseManifest};
  for (const auto* list : {&databases, &files}) {
    for (const auto& f : *list) {
      if (!f.is_string()) return "its manifest lists a name that is not a string";
      (list == &databases ? listed_dbs : listed_files).insert(f.get<std::string>());
    }
  }
  std::set<std::string> present;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    present.insert(name);
    const fs::file_type type = e.symlink_status(ec).type();
    if (listed_dbs.contains(name)) {
      if (type != fs::file_type::directory) return "'" + name + "' is not a directory";
      if (std::string why = not_a_sealed_database(e.path()); !why.empty()) {
        return "its database '" + name + "' is not whole: " + why;
      }
    } else if (listed_files.contains(name)) {
      if (type != fs::file_type::regular) return "'" + name + "' is not a regular file";
    } else {
      return "it holds '" + name + "', which its manifest does not list";
    }
  }
  if (ec) return "it cannot be listed: " + ec.message();
  for (const auto* names : {&listed_dbs, &listed_files}) {
    for (const std::string& name : *names) {
      if (!present.contains(name)) return "its manifest lists '" + name + "', which is missing";
    }
  }
  return {};
}

// Why `dir` is not a sealed database of ours, or "".
std::string not_a_sealed_database(const fs::path& dir) {
  std::ifstream in(dir / kDatabaseManifest);
  if (!in) {
    return "no " + std::string(kDatabaseManifest) +
           " manifest; a database of a cinesched before version 0.2 has none: remove it yourself "
           "if it is one";
  }
  const nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  // Each field's type is checked before its value is read: json::value()
  // throws on a field of another type, which made a damaged manifest end
  // the run with exit 3 instead of this refusal.
  auto field = [&](const char* key) -> const nlohmann::json* {
    if (!manifest.is_object()) return nullptr;
    const auto it = manifest.find(key);
    return it == manifest.end() ? nullptr : &*it;
  };
  const nlohmann::json* program = field("program");
  const nlohmann::json* format = field("format");
  const nlohmann::json* files = field("files");
  const nlohmann::json* layout = field("layout");
  if (program && program->is_string() && *program == kProgram && format &&
      format->is_number_integer() && *format == kTimeStepsFormat && layout && layout->is_string() &&
      *layout == kTimeStepsLayout) {
    return time_steps_layout_problem(dir);
  }
  const nlohmann::json* databases = field("databases");
  if (program && program->is_string() && *program == kProgram && format &&
      format->is_number_integer() && *format == kPoliciesFormat && layout && layout->is_string() &&
      *layout == kPoliciesLayout && databases && databases->is_array() && files &&
      files->is_array()) {
    return policies_layout_problem(dir, *databases, *files);
  }
  if (!program || !program->is_string() || *program != kProgram || !format ||
      !format->is_number_integer() || *format != kFormatVersion || !files || !files->is_array()) {
    return "its " + std::string(kDatabaseManifest) + " is not a cinesched manifest (format " +
           std::to_string(kFormatVersion) + ", " + std::to_string(kTimeStepsFormat) +
           " with layout " + kTimeStepsLayout + ", or " + std::to_string(kPoliciesFormat) +
           " with layout " + kPoliciesLayout + ")";
  }
  std::set<std::string> listed{kDatabaseManifest};
  for (const auto& f : *files) {
    if (!f.is_string()) return "its manifest lists a file name that is not a string";
    listed.insert(f.get<std::string>());
  }
  std::set<std::string> present;
  try {
    present = file_names(dir);
  } catch (const std::exception& e) {
    return std::string("it holds more than files: ") + e.what();
  }
  for (const std::string& name : present) {
    if (!listed.contains(name)) return "it holds '" + name + "', which its manifest does not list";
  }
  for (const std::string& name : listed) {
    if (!present.contains(name)) return "its manifest lists '" + name + "', which is missing";
  }
  return {};
}

// `<target>.partial-<pid>-XXXXXX`, or that with ".old": the names
// make_staging_directory and seal give.
bool is_staging_name(const std::string& name, const std::string& prefix) {
  if (!name.starts_with(prefix)) return false;
  std::string_view rest = std::string_view(name).substr(prefix.size());
  if (rest.ends_with(".old")) rest.remove_suffix(4);
  const std::size_t dash = rest.find('-');
  if (dash == 0 || dash == std::string_view::npos || rest.size() - dash - 1 != 6) return false;
  for (char c : rest.substr(0, dash))
    if (c < '0' || c > '9') return false;
  for (char c : rest.substr(dash + 1))
    if (!std::isalnum(static_cast<unsigned char>(c))) return false;
  return true;
}

// A staging directory of ours beside `target`: named so, and marked (an
// empty one is what a kill right after its mkdir leaves).
bool is_ours(const fs::path& dir, const fs::path& target) {
  std::error_code ec;
  if (!fs::is_directory(fs::symlink_status(dir, ec))) return false;
  if (!is_staging_name(dir.filename().string(), target.filename().string() + ".partial-")) {
    return false;
  }
  return fs::is_empty(dir, ec) || fs::exists(dir / kStagingMarker, ec) ||
         not_a_sealed_database(dir).empty();
}

// Why something named like our staging beside `target` is in the way, or "":
// a user's `<target>.partial...` is never taken for ours, nor removed.
std::string staging_names_problem(const fs::path& target) {
  const std::string prefix = target.filename().string() + ".partial";
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(directory_of(target), ec)) {
    const std::string name = e.path().filename().string();
    if ((name == prefix || name.starts_with(prefix + "-")) && !is_ours(e.path(), target)) {
      return quoted(e.path()) + " is in the way: this program stages " + quoted(target) +
             " beside it under names starting '" + target.filename().string() +
             ".partial-', and this one was not made by it; move it elsewhere";
    }
  }
  return {};
}

// The kind of database a layout is, as a refusal names it.
std::string kind_of(SealedLayout layout) {
  return layout == SealedLayout::policies
             ? "a directory of one database per policy (as render --policy all writes it)"
             : "a database of one image set (as render --policy NAME or a Session writes it)";
}

// A directory a cinesched before the policies layout wrote with --policy
// all: the databases, and the files `.cinesched-files` lists beside them.
bool is_legacy_policies_directory(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(dir / kOwnedFilesList, ec))) return false;
  std::set<std::string> owned{kOwnedFilesList};
  std::ifstream in(dir / kOwnedFilesList);
  for (std::string line; std::getline(in, line);) owned.insert(line);
  bool any_database = false;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const fs::file_type type = e.symlink_status(ec).type();
    if (type == fs::file_type::regular && owned.contains(e.path().filename().string())) continue;
    if (type != fs::file_type::directory || !not_a_sealed_database(e.path()).empty()) return false;
    any_database = true;
  }
  return !ec && any_database;
}

// database_replace_problem without the look at the names beside `target`.
std::string replace_problem(const fs::path& target, SealedLayout layout);

// One flock per path and process: flock belongs to an open file, so a second
// lock of the same path in this process would refuse its own holder.
struct HeldLock {
  int fd;
  int users;
  pid_t pid;  // a forked child inherits the map, not the lock
};
std::mutex held_mutex;
std::map<std::string, HeldLock>& held_locks() {
  static std::map<std::string, HeldLock> locks;
  return locks;
}

std::string lock_owner_line() {
  return std::string(kProgram) + " " + std::to_string(::getpid()) + "\n";
}

// Removes a staging directory that holds the database a swap replaced, so
// that a kill at any instant leaves something is_ours() knows: the marker
// goes in first and out last (a database half removed would otherwise be
// neither a sealed database nor a staging, and would block every later
// run). Best effort: the new database is already in place.
void remove_replaced(const fs::path& dir) {
  std::error_code ec;
  try {
    write_file_in_place(dir / kStagingMarker, lock_owner_line());
  } catch (const std::exception&) {
    // A disk too full for the marker: the old manifest, removed last,
    // marks the directory until it is empty.
  }
  // The manifest last but one: a database that has it is ours too.
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const fs::path name = e.path().filename();
    if (name != kStagingMarker && name != kDatabaseManifest) fs::remove_all(e.path(), ec);
  }
  fs::remove(dir / kDatabaseManifest, ec);
  fs::remove(dir / kStagingMarker, ec);
  fs::remove(dir, ec);
}

// `<target>.partial-<pid>-XXXXXX`, new, made by mkdir as any directory of
// the user's would be (not mkdtemp, whose 0700 the sealed database would
// keep): the umask and the parent's default ACL decide who may read it.
fs::path make_staging_directory(const fs::path& target) {
  static constexpr char kChars[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  std::random_device random;
  std::uniform_int_distribution<int> pick(0, int(sizeof kChars) - 2);
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string suffix(6, ' ');
    for (char& c : suffix) c = kChars[pick(random)];
    const fs::path dir = target.parent_path() / (target.filename().string() + ".partial-" +
                                                 std::to_string(::getpid()) + "-" + suffix);
    if (::mkdir(dir.c_str(), 0777) == 0) return dir;
    if (errno != EEXIST) break;
  }
  throw std::runtime_error("cannot create a staging directory beside " + quoted(target) + ": " +
                           errno_text());
}

}  // namespace

namespace {

std::string replace_problem(const fs::path& target, SealedLayout layout) {
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(target, ec);
  if (!fs::exists(status)) return {};
  if (fs::is_symlink(status)) return quoted(target) + " is a symbolic link; refusing to replace it";
  if (!fs::is_directory(status)) return quoted(target) + " exists and is not a directory";
  if (fs::is_empty(target, ec)) return {};
  if (layout == SealedLayout::policies && is_legacy_policies_directory(target)) return {};
  if (std::string why = not_a_sealed_database(target); !why.empty()) {
    return quoted(target) + " is not a database this program wrote (" + why +
           "); refusing to replace it";
  }
  // Each kind replaces only its own kind: one image set and time steps are
  // the same kind (a Session's database may be rendered again by the CLI).
  const bool policies_there = sealed_layout(target) == SealedLayout::policies;
  if (policies_there != (layout == SealedLayout::policies)) {
    return quoted(target) + " is " +
           kind_of(policies_there ? SealedLayout::policies : SealedLayout::listed_files) +
           ", and this run writes " + kind_of(layout) +
           "; refusing to replace it: choose another path, or remove it yourself";
  }
  return {};
}

}  // namespace

std::string database_replace_problem(const fs::path& target, SealedLayout layout) {
  if (std::string why = replace_problem(target, layout); !why.empty()) return why;
  return staging_names_problem(target);
}

OutputLock::OutputLock(const fs::path& target) : path_(target.string() + ".lock") {
  fs::create_directories(directory_of(path_));
  std::lock_guard guard(held_mutex);
  auto& locks = held_locks();
  if (auto it = locks.find(path_.string()); it != locks.end() && it->second.pid == ::getpid()) {
    ++it->second.users;
    fd_ = it->second.fd;
    return;
  }
  while (true) {
    const bool existed = fs::exists(fs::symlink_status(path_));
    int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0)
      throw std::runtime_error("cannot create the lock file " + quoted(path_) + ": " +
                               errno_text());
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      char text[64] = {};
      ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
      ::close(fd);
      std::string holder = n > 0 ? std::string(text, std::size_t(n)) : std::string();
      while (!holder.empty() && holder.back() == '\n') holder.pop_back();
      throw OutputBusy(quoted(target) + " is being written by another run (lock " + quoted(path_) +
                       (holder.empty() ? "" : " held by " + holder) + ")");
    }
    // The holder before us may have removed the file between our open and
    // our flock: then we hold a lock on a name nobody sees, and try again.
    struct stat by_fd {
    }, by_name{};
    if (::fstat(fd, &by_fd) != 0 || ::stat(path_.c_str(), &by_name) != 0 ||
        by_fd.st_ino != by_name.st_ino || by_fd.st_dev != by_name.st_dev) {
      ::close(fd);
      continue;
    }
    if (existed && by_fd.st_size > 0) {
      // A lock file left by a killed run of ours says so; any other file of
      // that name is the user's, and stays.
      char text[64] = {};
      ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
      if (n <= 0 || std::string(text, std::size_t(n)).rfind(std::string(kProgram) + " ", 0) != 0) {
        ::close(fd);
        throw std::runtime_error(quoted(path_) + " exists and was not written by " + kProgram +
                                 "; refusing to use it as the lock of " + quoted(target));
      }
    }
    const std::string line = lock_owner_line();
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, line.data(), line.size(), 0) != ssize_t(line.size())) {
      const std::string why = errno == 0 ? "a short write" : errno_text();
      // A full disk: the lock file made here goes again (still locked, so
      // no other run holds it meanwhile).
      if (!existed) ::unlink(path_.c_str());
      ::close(fd);
      throw std::runtime_error("cannot write the lock file " + quoted(path_) + ": " + why);
    }
    fd_ = fd;
    locks[path_.string()] = {fd, 1, ::getpid()};
    return;
  }
}

OutputLock::~OutputLock() {
  std::lock_guard guard(held_mutex);
  auto& locks = held_locks();
  auto it = locks.find(path_.string());
  if (it == locks.end() || it->second.pid != ::getpid() || --it->second.users > 0) return;
  // Removed while still locked: whoever opened it meanwhile sees the name
  // gone after its flock and makes a new one.
  ::unlink(path_.c_str());
  ::close(it->second.fd);
  locks.erase(it);
}

std::vector<std::string> recover_interrupted(const fs::path& target, const fs::path& spare) {
  std::vector<std::string> actions;
  std::vector<fs::path> sealed_new, sealed_old, leftovers;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(directory_of(target), ec)) {
    const std::string name = e.path().filename().string();
    if (!is_ours(e.path(), target)) continue;
    if (!spare.empty() && e.path() == spare) continue;
    const bool complete = not_a_sealed_database(e.path()).empty();
    if (complete && name.ends_with(".old")) {
      sealed_old.push_back(e.path());
    } else if (complete) {
      sealed_new.push_back(e.path());
    } else {
      leftovers.push_back(e.path());
    }
  }
  if (!fs::exists(fs::symlink_status(target))) {
    // A kill between moving the old database aside and moving the new one
    // in: the new one is complete, so it is the one to keep.
    auto& keep = !sealed_new.empty() ? sealed_new : sealed_old;
    if (!keep.empty()) {
      fs::rename(keep.back(), target);
      actions.push_back("restored the complete database " + quoted(keep.back()) + " to " +
                        quoted(target) + " (an earlier run was killed while replacing it)");
      keep.pop_back();
    }
  }
  for (auto* group : {&sealed_new, &sealed_old, &leftovers}) {
    for (const fs::path& p : *group) {
      fs::remove_all(p);
      actions.push_back("removed " + quoted(p) + ", left by an interrupted run");
    }
  }
  return actions;
}

fs::path find_interrupted(const fs::path& target, const std::string& job) {
  const std::string prefix = target.filename().string() + ".partial-";
  fs::path best;
  std::size_t best_files = 0;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(directory_of(target), ec)) {
    const fs::path& dir = e.path();
    if (!is_staging_name(dir.filename().string(), prefix) ||
        dir.filename().string().ends_with(".old") ||
        !fs::is_directory(fs::symlink_status(dir, ec)) || !fs::exists(dir / kStagingMarker, ec)) {
      continue;
    }
    std::ifstream in(dir / kStagingJob);
    const nlohmann::json recorded = nlohmann::json::parse(in, nullptr, false);
    if (recorded.is_discarded() || recorded != nlohmann::json::parse(job, nullptr, false)) continue;
    std::size_t files = 0;
    for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
         it.increment(ec)) {
      ++files;
    }
    if (best.empty() || files > best_files) {
      best = dir;
      best_files = files;
    }
  }
  return best;
}

std::optional<SealedLayout> sealed_layout(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(fs::symlink_status(dir, ec)) || fs::is_empty(dir, ec) ||
      !not_a_sealed_database(dir).empty()) {
    return std::nullopt;
  }
  std::ifstream in(dir / kDatabaseManifest);
  const nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  const int format = manifest.value("format", 0);
  return format == kTimeStepsFormat  ? SealedLayout::time_steps
         : format == kPoliciesFormat ? SealedLayout::policies
                                     : SealedLayout::listed_files;
}

std::string sealed_job(const fs::path& dir) {
  if (!not_a_sealed_database(dir).empty()) return {};
  std::ifstream in(dir / kDatabaseManifest);
  const nlohmann::json manifest = nlohmann::json::parse(in, nullptr, false);
  if (manifest.is_discarded() || !manifest.contains("job") || !manifest["job"].is_object()) {
    return {};
  }
  return manifest["job"].dump();
}

StagedDatabase::StagedDatabase(const fs::path& target, const std::string& job,
                               const fs::path& adopt)
    : target_(target), job_(job) {
  fs::create_directories(directory_of(target));
  dir_ = make_staging_directory(target);
  if (!adopt.empty()) {
    // One rename onto the empty directory: a kill leaves the files under
    // one name or the other, never split between them.
    if (::rename(adopt.c_str(), dir_.c_str()) != 0) {
      const std::string why = errno_text();
      fs::remove(dir_);
      throw std::runtime_error("cannot take over " + quoted(adopt) + ": " + why);
    }
    adopted_ = true;
  }
  // A full disk fails these writes: the directory made above goes with the
  // exception (a destructor does not run for a constructor that throws),
  // an adopted one stays whole for the next --resume.
  try {
    if (adopted_) {
      // What a killed write or seal left half done (".image_0003.png.tmp",
      // ".data.csv.tmp", a manifest's ".tmp") is not part of the database.
      for (const fs::directory_entry& e : fs::directory_iterator(dir_)) {
        const std::string name = e.path().filename().string();
        if (name.starts_with(".") && name != kStagingMarker && name != kStagingJob &&
            e.symlink_status().type() == fs::file_type::regular)
          fs::remove(e.path());
      }
    }
    // The marker is the first name in a new staging directory, made in
    // place: a kill at any moment leaves the directory empty or marked,
    // never holding only a temporary (which would make it not ours). The
    // job is written whole or not at all: an adopted staging keeps the one
    // it had until the new one is complete.
    write_file_in_place(dir_ / kStagingMarker, lock_owner_line());
    if (!job.empty()) write_file_atomically(dir_ / kStagingJob, job + "\n", {.sync = Sync::later});
  } catch (...) {
    std::error_code ec;
    if (!adopted_) fs::remove_all(dir_, ec);
    throw;
  }
}

StagedDatabase::~StagedDatabase() {
  // A resumed database holds images of earlier runs: a failure keeps them
  // for the next --resume (a run without it removes them).
  if (sealed_ || adopted_) return;
  std::error_code ec;
  fs::remove_all(dir_, ec);  // a failed run leaves nothing behind
}

void StagedDatabase::seal(SealedLayout layout) {
  nlohmann::ordered_json manifest = {{"program", kProgram}};
  if (layout == SealedLayout::listed_files) {
    manifest["format"] = kFormatVersion;
  } else if (layout == SealedLayout::policies) {
    manifest["format"] = kPoliciesFormat;
    manifest["layout"] = kPoliciesLayout;
  } else {
    manifest["format"] = kTimeStepsFormat;
    manifest["layout"] = kTimeStepsLayout;
  }
  if (!job_.empty()) manifest["job"] = nlohmann::ordered_json::parse(job_);
  if (layout == SealedLayout::listed_files) {
    std::set<std::string> names = file_names(dir_);
    names.erase(kStagingMarker);
    names.erase(kStagingJob);
    manifest["files"] = std::vector<std::string>(names.begin(), names.end());
    for (const std::string& name : names) sync_path(dir_ / name);
  } else if (layout == SealedLayout::policies) {
    // Each database was sealed (and synced) in here; the files beside them
    // are synced now.
    std::vector<std::string> databases, files;
    for (const fs::directory_entry& e : fs::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (name == kStagingMarker || name == kStagingJob) continue;
      const fs::file_type type = e.symlink_status().type();
      if (type == fs::file_type::directory && not_a_sealed_database(e.path()).empty()) {
        databases.push_back(name);
      } else if (type == fs::file_type::regular && !name.starts_with(".")) {
        files.push_back(name);
        sync_path(e.path());
      } else {
        throw std::runtime_error(quoted(e.path()) +
                                 " is neither a sealed database nor a file; not sealing " +
                                 quoted(target_));
      }
    }
    std::sort(databases.begin(), databases.end());
    std::sort(files.begin(), files.end());
    manifest["databases"] = databases;
    manifest["files"] = files;
  } else {
    // The layout's files beside data.csv; its images were synced by their
    // writers, their directories by the step that published them.
    for (const fs::directory_entry& e : fs::directory_iterator(dir_)) {
      if (e.symlink_status().type() == fs::file_type::regular) sync_path(e.path());
    }
  }
  // Its directory is synced below, before the swap that publishes it.
  write_file_atomically(dir_ / kDatabaseManifest, manifest.dump(1) + "\n",
                        {.sync = Sync::contents});
  // The marker goes only now: at every instant the directory carries the
  // marker or a manifest, so recover_interrupted knows it for ours.
  fs::remove(dir_ / kStagingJob);
  fs::remove(dir_ / kStagingMarker);
  sync_path(dir_);

  if (std::string why = replace_problem(target_, layout); !why.empty()) {
    throw std::runtime_error(why);
  }
  if (!fs::exists(fs::symlink_status(target_))) {
    if (::renameat2(AT_FDCWD, dir_.c_str(), AT_FDCWD, target_.c_str(), RENAME_NOREPLACE) != 0 &&
        (errno != EINVAL || ::rename(dir_.c_str(), target_.c_str()) != 0)) {
      throw std::runtime_error("cannot move " + quoted(dir_) + " to " + quoted(target_) + ": " +
                               errno_text());
    }
    sealed_ = true;
  } else if (::renameat2(AT_FDCWD, dir_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) == 0) {
    sealed_ = true;
    remove_replaced(dir_);  // the old database, now under the staging name
  } else if (errno == EINVAL || errno == ENOSYS) {
    // No atomic exchange here: old aside, new in; recover_interrupted
    // repairs a kill between the two renames.
    const fs::path aside = dir_.string() + ".old";
    fs::rename(target_, aside);
    fs::rename(dir_, target_);
    sealed_ = true;
    fs::remove_all(aside);
  } else {
    throw std::runtime_error("cannot replace " + quoted(target_) + ": " + errno_text());
  }
  sync_path(directory_of(target_));
}

namespace {

std::set<std::string> owned_files(const fs::path& dir) {
  std::set<std::string> names;
  std::ifstream in(dir / kOwnedFilesList);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) names.insert(line);
  }
  return names;
}

}  // namespace

std::string owned_file_problem(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(file, ec))) return {};
  if (owned_files(directory_of(file)).contains(file.filename().string()) &&
      fs::is_regular_file(fs::symlink_status(file, ec))) {
    return {};
  }
  return quoted(file) + " exists and was not written by " + kProgram + "; refusing to overwrite it";
}

void write_owned_file(const fs::path& file, const std::string& text) {
  const fs::path dir = directory_of(file);
  std::set<std::string> names = owned_files(dir);
  if (names.insert(file.filename().string()).second) {
    // Listed before it exists: a kill between the two leaves a name whose
    // file is absent, which owned_file_problem accepts.
    std::string list;
    for (const std::string& n : names) list += n + "\n";
    write_file_atomically(dir / kOwnedFilesList, list);
  }
  write_file_atomically(file, text);
}

bool path_within(const fs::path& path, const fs::path& dir) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  const fs::path d = fs::weakly_canonical(fs::absolute(dir), ec);
  const fs::path rel = p.lexically_relative(d);
  return !rel.empty() && *rel.begin() != "..";
}

}  // namespace cinesched
