#pragma once
/// @brief The compositing algorithms by kind and name, so tests and tools can sweep them all.
///
/// Each algorithm lives in its own file (direct_send.cpp, binary_swap.cpp,
/// radix_k.cpp) behind one signature: it builds the SwapSchedule that the
/// shared exchange engine (swap_composite.hpp) runs.
#include <span>
#include <string_view>

#include "composite/compositor.hpp"
#include "composite/swap_schedule.hpp"

namespace cinesched {

using ScheduleFn = SwapSchedule (*)(int ranks, const CompositeOptions& options);

struct CompositorEntry {
  CompositorKind kind;
  std::string_view name;  ///< as on the command line: "direct-send", ...
  ScheduleFn schedule;
};

/// Every algorithm, in CompositorKind order.
std::span<const CompositorEntry> compositors();
/// Throws std::invalid_argument for a value outside the enum.
const CompositorEntry& compositor(CompositorKind kind);

/// One round in which every rank takes 1/P of the range from all others.
SwapSchedule direct_send_schedule(int ranks, const CompositeOptions& options);
/// Rounds of pairs; P not a power of two folds ranks 2i+1 into 2i first.
SwapSchedule binary_swap_schedule(int ranks, const CompositeOptions& options);
/// Rounds of groups of k (options.radix_k, default 8 as in IceT).
SwapSchedule radix_k_schedule(int ranks, const CompositeOptions& options);

}  // namespace cinesched
