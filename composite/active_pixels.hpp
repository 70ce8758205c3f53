#pragma once
/// @brief Active-pixel run-length encoding: background runs (depth +inf) are never sent.
///
/// A message covers a range of pixels that may span several buffers (the
/// images of a batch); the encoding only sees pixel positions, so sender and
/// receiver may split that range into different buffers. Layout, in 32-bit
/// words: [runs, active] then `runs` pairs (background, active) then the
/// active depths, then each payload plane's active words. If that would not
/// be smaller than the raw pixels, the message is raw: [kRawMarker, count],
/// depth, planes. Background pixels are assumed to carry zero payload, as
/// Image(type, w, h) creates them.
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "composite/pixel_kernels.hpp"

namespace cinesched {

/// An encoded message, in 32-bit words.
using WordBuffer = std::vector<std::uint32_t, UninitAllocator<std::uint32_t>>;

/// `count` consecutive pixels of a read-only buffer; with a null
/// pixels.depth, `count` background pixels that are never read (a
/// sub-image's pixels outside its Image::written() span).
struct PixelSegment {
  PixelsCRef pixels;
  std::size_t count = 0;
};

/// `count` consecutive pixels of a writable buffer.
struct PixelSegmentRef {
  PixelsRef pixels;
  std::size_t count = 0;
};

/// First word of a raw message (see the layout above).
inline constexpr std::uint32_t kRawMessageMarker = 0xFFFFFFFFu;

/// Largest message, in words, that encoding `pixels` pixels can produce.
std::size_t max_encoded_words(std::size_t pixels, int planes);

/// True if every segment of `src` has pixels and all of them are active:
/// its message would be raw, so it can go straight from where it lies
/// (composite/exchange.hpp) instead of being copied into one. Stops at the
/// first background pixel.
bool all_active(std::span<const PixelSegment> src);

/// The runs of active pixels of an encoded message as [first, last) from
/// its first pixel, in order, runs less than `merge_gap` apart merged (a raw
/// message: one run of all its pixels). Throws as composite_active_pixels.
std::vector<std::pair<std::size_t, std::size_t>> active_runs(std::span<const std::uint32_t> message,
                                                             std::size_t merge_gap);

/// Encodes the concatenation of `src` into `out` (replacing its contents).
void encode_active_pixels(std::span<const PixelSegment> src, int planes, WordBuffer& out);

/// Composites an encoded message into the concatenation of `dst`, which must
/// cover exactly the encoded pixel count; throws std::runtime_error on a
/// malformed message. `src_wins_ties` as in composite_into.
void composite_active_pixels(std::span<const std::uint32_t> message,
                             std::span<const PixelSegmentRef> dst, int planes, bool src_wins_ties);

/// composite_active_pixels onto a copy of `under` (same pixel count as
/// `dst`, segments without pixels background) in `dst`, in one pass that
/// never reads `dst`: a part's first arriving message merges with the pixels
/// this rank keeps instead of their being copied first.
void composite_active_pixels_over(std::span<const std::uint32_t> message,
                                  std::span<const PixelSegment> under,
                                  std::span<const PixelSegmentRef> dst, int planes,
                                  bool src_wins_ties);

/// Writes the pixels of an encoded message into the concatenation of `dst`,
/// every one of them (background runs as background), whatever `dst` held:
/// a decode onto memory that need not be cleared first. Throws as
/// composite_active_pixels.
void decode_active_pixels(std::span<const std::uint32_t> message,
                          std::span<const PixelSegmentRef> dst, int planes);

}  // namespace cinesched
