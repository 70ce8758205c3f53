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
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "composite/pixel_kernels.hpp"

namespace cinesched {

/// Allocator whose resize() leaves new elements uninitialised: message and
/// strip buffers are always overwritten, and zeroing them first would cost
/// one more pass over memory than the composite itself needs.
template <class T>
struct UninitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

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

/// Largest message, in words, that encoding `pixels` pixels can produce.
std::size_t max_encoded_words(std::size_t pixels, int planes);

/// Encodes the concatenation of `src` into `out` (replacing its contents).
void encode_active_pixels(std::span<const PixelSegment> src, int planes, WordBuffer& out);

/// Composites an encoded message into the concatenation of `dst`, which must
/// cover exactly the encoded pixel count; throws std::runtime_error on a
/// malformed message. `src_wins_ties` as in composite_into.
void composite_active_pixels(std::span<const std::uint32_t> message,
                             std::span<const PixelSegmentRef> dst, int planes, bool src_wins_ties);

}  // namespace cinesched
