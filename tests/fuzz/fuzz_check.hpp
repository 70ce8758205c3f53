#pragma once
/// @brief What the fuzz targets share: an invariant check that fails as a crash.
///
/// libFuzzer (and tests/fuzz/replay_main.cpp) count a signal, a sanitizer
/// report or an escaping exception as a crash. A target catches only the
/// exception its parser documents for bad input; FUZZ_CHECK turns a broken
/// promise about a result that was accepted into an abort with its reason.
#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(condition, what)                                                              \
  do {                                                                                           \
    if (!(condition)) {                                                                          \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK(%s) failed: %s\n", __FILE__, __LINE__, #condition, \
                   what);                                                                        \
      std::abort();                                                                              \
    }                                                                                            \
  } while (false)
