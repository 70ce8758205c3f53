// Direct send: a single swap round with one group of all P ranks. Rank j
// receives span j of the range from every other rank, which is the simplest
// schedule and the one with the fewest rounds but P - 1 messages per rank.
#include "composite/registry.hpp"

namespace cinesched {

SwapSchedule direct_send_schedule(int ranks, const CompositeOptions& /*options*/) {
  if (ranks == 1) return SwapSchedule(1, {}, {});
  return SwapSchedule(ranks, {}, {ranks});
}

}  // namespace cinesched
