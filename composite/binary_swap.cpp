// Binary swap (Ma et al. 1994): log2 P rounds, each halving the range between
// two partners. For P = 2^m + r the r odd ranks 1, 3, ..., 2r - 1 first fold
// their whole range into the even rank below. Folding neighbours (rather than
// rank p + 2^m into p) keeps every merged set a contiguous block of ranks, so
// the lower-rank tie-break stays exact.
#include <bit>

#include "composite/registry.hpp"

namespace cinesched {

SwapSchedule binary_swap_schedule(int ranks, const CompositeOptions& /*options*/) {
  const int power = int(std::bit_floor(unsigned(ranks)));
  std::vector<int> folded;
  for (int i = 0; i < ranks - power; ++i) folded.push_back(2 * i + 1);
  std::vector<int> k(std::size_t(std::countr_zero(unsigned(power))), 2);
  return SwapSchedule(ranks, std::move(folded), std::move(k));
}

}  // namespace cinesched
