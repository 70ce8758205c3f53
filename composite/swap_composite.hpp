#pragma once
/// @brief The exchange engine behind every compositor: runs a SwapSchedule over a batch.
///
/// The batch is composited as one long pixel range (the paper's MC: n images
/// treated as one large image), ordered so that the part a member ends with
/// covers the images its rank owns where the counts allow; whatever lies
/// elsewhere is then sent, active pixels only, to the image's owner.
#include <span>
#include <vector>

#include "composite/compositor.hpp"
#include "composite/swap_schedule.hpp"
#include "render/image.hpp"
#include "runtime/comm.hpp"

namespace cinesched {

/// Composites locals[i] (same on every rank: type, size) onto owners[i] and
/// returns this rank's images in batch order, on `context`'s private
/// communicator; arguments already checked to agree on all ranks; an
/// internal failure once messages are in flight aborts the job instead of
/// leaving the other ranks waiting.
std::vector<Image> swap_composite(CompositeContext& context, const SwapSchedule& schedule,
                                  std::span<const Image* const> locals, std::span<const int> owners,
                                  CompositeStats& stats);

}  // namespace cinesched
