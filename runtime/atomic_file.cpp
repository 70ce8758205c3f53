#include "runtime/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace cinesched {
namespace fs = std::filesystem;
namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

[[noreturn]] void fail(const std::string& what, const fs::path& path, int error) {
  throw std::runtime_error(what + " " + quoted(path) + ": " + std::strerror(error));
}

// Writes all of `bytes` to `fd`; 0, or the system's reason.
int write_all(int fd, std::string_view bytes) {
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    if (n == 0) return ENOSPC;
    done += std::size_t(n);
  }
  return 0;
}

// Opens the temporary for `path`; returns its descriptor, `tmp` its name.
int open_temporary(const fs::path& path, bool unique, fs::path& tmp) {
  if (!unique) {
    tmp = temporary_name(path);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
    if (fd < 0) fail("cannot write", path, errno);
    return fd;
  }
  for (unsigned attempt = 0;; ++attempt) {
    tmp = path.parent_path() / ("." + path.filename().string() + ".tmp-" +
                                std::to_string(::getpid()) + "-" + std::to_string(attempt));
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    if (errno != EEXIST || attempt == 100) fail("cannot write", path, errno);
  }
}

// The rename and what follows it, once the temporary `tmp` is complete.
void publish(const fs::path& tmp, const fs::path& path, const AtomicWrite& how) {
  if (how.before_rename) how.before_rename();
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename the new file to", path, errno);
  if (how.sync == Sync::contents_and_name) {
    sync_path(path.parent_path().empty() ? fs::path(".") : path.parent_path());
  }
}

void remove_quietly(const fs::path& tmp) {
  std::error_code ignored;
  fs::remove(tmp, ignored);
}

}  // namespace

fs::path temporary_name(const fs::path& path) {
  return path.parent_path() / ("." + path.filename().string() + ".tmp");
}

void sync_path(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail("cannot open", path, errno);
  const int rc = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0) fail("cannot sync", path, error);
}

void write_file_atomically(const fs::path& path, std::string_view bytes, const AtomicWrite& how) {
  fs::path tmp;
  const int fd = open_temporary(path, how.unique_temporary, tmp);
  int error = write_all(fd, bytes);
  if (error == 0 && how.sync != Sync::later && ::fsync(fd) != 0) error = errno;
  // close() reports what a network file system could not write back.
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) {
    remove_quietly(tmp);
    fail("cannot write", path, error);
  }
  try {
    publish(tmp, path, how);
  } catch (...) {
    remove_quietly(tmp);
    throw;
  }
}

void write_file_in_place(const fs::path& path, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd < 0) fail("cannot write", path, errno);
  int error = write_all(fd, bytes);
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) fail("cannot write", path, error);
}

void write_file_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write,
                           const AtomicWrite& how) {
  fs::path tmp;
  const int fd = open_temporary(path, how.unique_temporary, tmp);
  ::close(fd);
  try {
    write(tmp);
    if (how.sync != Sync::later) sync_path(tmp);
    publish(tmp, path, how);
  } catch (...) {
    remove_quietly(tmp);
    throw;
  }
}

}  // namespace cinesched
