#pragma once
/// @brief Nearest-fragment pixel kernels over planar (structure-of-arrays) pixels, no MPI.
///
/// A pixel is one depth float followed by `planes` 32-bit payload words, each
/// stored in its own plane `plane_stride` words apart, exactly as in Image, so
/// one kernel serves static (1 payload plane) and explorable (3) pixels.
#include <cstddef>
#include <cstdint>

#include "render/image.hpp"

namespace cinesched {

/// Mutable view of `count` consecutive pixels: depth[i], payload[k * plane_stride + i].
struct PixelsRef {
  float* depth = nullptr;
  std::uint32_t* payload = nullptr;
  std::size_t plane_stride = 0;
};

/// Read-only view, same layout as PixelsRef.
struct PixelsCRef {
  const float* depth = nullptr;
  const std::uint32_t* payload = nullptr;
  std::size_t plane_stride = 0;
};

/// An image's pixels from `offset` on, as kernel views (planes are
/// `image.pixels()` words apart).
inline PixelsCRef pixels_of(const Image& image, std::size_t offset = 0) {
  return {image.depth().data() + offset,
          image.planes() > 0 ? image.plane(0).data() + offset : nullptr, image.pixels()};
}
inline PixelsRef pixels_of(Image& image, std::size_t offset = 0) {
  return {image.depth().data() + offset,
          image.planes() > 0 ? image.plane(0).data() + offset : nullptr, image.pixels()};
}

/// For each of `count` pixels keeps the nearer of dst and src in dst: the
/// smaller depth, and at equal depth the smaller payload, compared as
/// unsigned words in plane order. That is a total order on fragments, the
/// one the renderer applies among a rank's own hits (render/renderer.cpp):
/// the result is the same in any order of composites and for any split of
/// the scene over ranks. `src_wins_ties` has no effect (equal depth and
/// payload is the same fragment); it is kept for the callers that pass it.
void composite_into(PixelsRef dst, PixelsCRef src, std::size_t count, int planes,
                    bool src_wins_ties);

/// composite_into(dst, src) onto a copy of `under` in dst, in one pass:
/// dst's pixels are not read, and dst must not overlap under or src.
void composite_over(PixelsRef dst, PixelsCRef under, PixelsCRef src, std::size_t count, int planes,
                    bool src_wins_ties);

/// Copies `count` pixels (depth and `planes` payload planes) from src to dst.
void copy_pixels(PixelsRef dst, PixelsCRef src, std::size_t count, int planes);

/// Makes `count` pixels of dst background (depth +inf, payload 0).
void fill_background(PixelsRef dst, std::size_t count, int planes);

}  // namespace cinesched
