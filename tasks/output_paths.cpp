#include "tasks/output_paths.hpp"

#include <unistd.h>

#include "tasks/database_directory.hpp"

namespace cinesched {
namespace {

// Why `dir` could not be created and written, or "": its nearest existing
// ancestor must be a directory this process may write in. Nothing is made
// here, so a later check that fails leaves no directory behind.
std::string local_dir_problem(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  if (dir.empty()) return "the path is empty";
  std::error_code ec;
  fs::path existing = fs::absolute(dir, ec).lexically_normal();
  while (!fs::exists(existing, ec) && existing.has_relative_path())
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec)) return "'" + existing.string() + "' is not a directory";
  if (access(existing.c_str(), W_OK) != 0) return "cannot write in '" + existing.string() + "'";
  return {};
}

}  // namespace

std::filesystem::path database_path(const std::filesystem::path& dir) {
  if (dir.empty()) return dir;
  auto path = std::filesystem::absolute(dir).lexically_normal();
  // "db.cdb/" names the directory db.cdb, not an empty name inside it.
  return path.has_filename() ? path : path.parent_path();
}

std::string writable_dir_problem(const Comm& comm, const std::filesystem::path& dir) {
  return broadcast_string(comm, comm.rank() == 0 ? local_dir_problem(dir) : std::string());
}

std::string writable_file_problem(const Comm& comm, const std::filesystem::path& file) {
  namespace fs = std::filesystem;
  std::string why;
  if (comm.rank() == 0) {
    std::error_code ec;
    const fs::file_status status = fs::status(file, ec);
    if (fs::is_directory(status)) {
      why = "'" + file.string() + "' is a directory; name a file";
    } else if (fs::exists(status)) {
      if (access(file.c_str(), W_OK) != 0) why = "cannot write '" + file.string() + "'";
    } else {
      why = local_dir_problem(fs::absolute(file, ec).parent_path());
    }
  }
  return broadcast_string(comm, why);
}

std::string database_dir_problem(const Comm& comm, const std::vector<std::filesystem::path>& dbs,
                                 SealedLayout layout) {
  namespace fs = std::filesystem;
  std::string why;
  for (const fs::path& db : dbs) {
    if (comm.rank() != 0 || !why.empty()) break;
    if (db.empty()) {
      why = "the path is empty";
      break;
    }
    why = local_dir_problem(fs::absolute(db).parent_path());
    if (why.empty()) why = database_replace_problem(fs::absolute(db), layout);
  }
  return broadcast_string(comm, why);
}

}  // namespace cinesched
