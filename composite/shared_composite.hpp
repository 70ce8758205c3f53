#pragma once
/// @brief The in-place path: compositing on one node through the context's SharedArena.
///
/// Every rank reads every rank's sub-images where they lie and writes its
/// share of the rows straight into the owners' output images, which lie in
/// the owners' segments: no encoding, no message copy, no decode, no gather.
/// The batch is one long run of rows (every image's rows in batch order),
/// cut into short runs that the ranks claim one at a time from a counter in
/// the arena as they come free (SharedArena::claims()), so that a rank that
/// is slower or off its core composites fewer; each row is composited by
/// exactly one rank. Within a row only the columns of
/// the bands each sub-image was drawn in (Image::drawn()) are read, and only
/// those and the output's own drawn bands are written (a recycled output is
/// background outside them already): pixels no sub-image's band covers as
/// background. The output is then drawn in the union of the sub-images'
/// bands, so that its next use clears and writes no more. The kernels' total order on
/// fragments (composite/pixel_kernels.hpp) makes the result bit-identical to
/// the message path's whichever rank composites a pixel.
///
/// Synchronisation: one allgather of where every input and output lies
/// (which also agrees that the path can be taken and how the rows are
/// claimed), bracketed by MPI_Win_sync
/// so that the ranks' writes to their sub-images are seen, then the
/// composite, then SharedArena::synchronise(): after it every share is
/// visible to its owner and no rank reads a sub-image any more, so the
/// caller may reuse or free them.
#include <optional>
#include <span>
#include <vector>

#include "composite/compositor.hpp"
#include "render/image.hpp"

namespace cinesched {

/// multi_composite's arguments, already agreed on every rank. Returns this
/// rank's images in batch order if the shared path ran, nullopt on every
/// rank if it could not (options.transport is messages, the context has no
/// arena, an input lies outside it, or an owner's segment had no room for
/// its outputs): then the message path runs. With transport shared, the
/// cases but the last throw std::invalid_argument on every rank instead.
std::optional<std::vector<Image>> shared_composite(CompositeContext& context,
                                                   std::span<const Image* const> locals,
                                                   std::span<const int> owners,
                                                   const CompositeOptions& options,
                                                   CompositeStats& stats);

/// gather_images' arguments, already agreed: root copies each owner's
/// images straight from its segment, if every owned image of every rank lies
/// in the context's arena; nullopt on every rank otherwise (then messages).
std::optional<std::vector<Image>> shared_gather(CompositeContext& context,
                                                std::span<const Image* const> owned,
                                                std::span<const int> owners, int root);

}  // namespace cinesched
