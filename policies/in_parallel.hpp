#pragma once
/// @brief in_parallel: fn(0) .. fn(n - 1) side by side on the caller's oneTBB
/// arena (so within the threads the caller allows), rethrowing what the
/// lowest index threw, as a loop in order would have.
#include <tbb/parallel_for.h>

#include <cstddef>
#include <exception>
#include <vector>

namespace cinesched {

template <class Fn>
void in_parallel(std::size_t n, Fn&& fn) {
  std::vector<std::exception_ptr> failed(n);
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t k) {
    try {
      fn(k);
    } catch (...) {
      failed[k] = std::current_exception();
    }
  });
  for (const std::exception_ptr& e : failed) {
    if (e) std::rethrow_exception(e);
  }
}

}  // namespace cinesched
