#pragma once
/// @brief What the fuzz targets share: an invariant check that fails as a crash.
///
/// libFuzzer (and tests/fuzz/replay_main.cpp) count a signal, a sanitizer
/// report or an escaping exception as a crash. A target catches only the
/// exception its parser documents for bad input; FUZZ_CHECK turns a broken
/// promise about a result that was accepted into an abort with its reason.
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#define FUZZ_CHECK(condition, what)                                                              \
  do {                                                                                           \
    if (!(condition)) {                                                                          \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK(%s) failed: %s\n", __FILE__, __LINE__, #condition, \
                   what);                                                                        \
      std::abort();                                                                              \
    }                                                                                            \
  } while (false)

/// Writes all of `bytes` to `path` (0600), or aborts: a target's input as a file.
inline void fuzz_write_file(const std::string& path, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  FUZZ_CHECK(fd >= 0, "cannot write a file");
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    FUZZ_CHECK(n > 0, "cannot write a file");
    done += std::size_t(n);
  }
  ::close(fd);
}
