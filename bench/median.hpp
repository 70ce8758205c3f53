#pragma once
// Medians of repeated timings: what every bench reports, so that one
// stalled run does not move the figure.
#include <algorithm>
#include <chrono>
#include <vector>

namespace cinesched::bench {

/// The middle value of `values` (the upper middle one of an even count), or
/// 0 for none.
inline double median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

/// The median over `repeat` runs of fn(), in milliseconds.
template <class Fn>
double median_ms(int repeat, Fn&& fn) {
  std::vector<double> times;
  for (int k = 0; k < repeat; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    times.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return median(std::move(times));
}

}  // namespace cinesched::bench
