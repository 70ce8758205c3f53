// Radix-k (Peterka et al. 2009): P factored into group sizes k_0 k_1 ...;
// round r is a direct send inside groups of k_r. k = P is direct send and
// all 2s is binary swap; IceT's default target is k = 8.
#include "composite/registry.hpp"

namespace cinesched {

SwapSchedule radix_k_schedule(int ranks, const CompositeOptions& options) {
  return SwapSchedule(ranks, {}, radix_k_factors(ranks, options.radix_k));
}

}  // namespace cinesched
