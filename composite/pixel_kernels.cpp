#include "composite/pixel_kernels.hpp"

#include <algorithm>
#include <cstring>

namespace cinesched {
namespace {

// The plane count is a template argument for the two image types so that the
// whole pixel loop becomes one masked-blend vector loop; GCC 12 leaves it
// scalar without `omp simd` and __restrict. With Over, dst becomes the nearer
// of src and under (ud, up); without, of src and dst itself (ud, up unused:
// restrict forbids passing dst twice). Nearer: the smaller (depth, payload
// words in plane order), see composite_into.
template <int Planes, bool Over>
void composite_fixed(float* __restrict dd, std::uint32_t* __restrict dp, std::size_t ds,
                     const float* __restrict ud, const std::uint32_t* __restrict up, std::size_t us,
                     const float* __restrict sd, const std::uint32_t* __restrict sp, std::size_t ss,
                     std::size_t count) {
  static_assert(Planes == 1 || Planes == 3);
  // Planes are spelled out: GCC does not unroll an inner plane loop before
  // vectorising, and a loop left inside counts as control flow.
  std::uint32_t* __restrict d0 = dp;
  std::uint32_t* __restrict d1 = dp + ds;
  std::uint32_t* __restrict d2 = dp + 2 * ds;
  const std::uint32_t* __restrict u0 = Over ? up : nullptr;
  const std::uint32_t* __restrict u1 = Over ? up + us : nullptr;
  const std::uint32_t* __restrict u2 = Over ? up + 2 * us : nullptr;
  const std::uint32_t* __restrict s0 = sp;
  const std::uint32_t* __restrict s1 = sp + ss;
  const std::uint32_t* __restrict s2 = sp + 2 * ss;
#pragma omp simd
  for (std::size_t i = 0; i < count; ++i) {
    const float s = sd[i];
    const float d = Over ? ud[i] : dd[i];
    const std::uint32_t w0 = Over ? u0[i] : d0[i];
    // Bitwise & and | on the comparisons: no branch for GCC to if-convert.
    bool take;
    if constexpr (Planes == 1) {
      take = (s < d) | ((s == d) & (s0[i] < w0));
    } else {
      const std::uint32_t w1 = Over ? u1[i] : d1[i], w2 = Over ? u2[i] : d2[i];
      const bool words_less =
          (s0[i] < w0) | ((s0[i] == w0) & ((s1[i] < w1) | ((s1[i] == w1) & (s2[i] < w2))));
      take = (s < d) | ((s == d) & words_less);
    }
    // An all-ones/all-zeros word mask instead of `take ? a : b`: GCC 12
    // if-converts the ternary on loaded words poorly ("control flow in loop").
    const std::uint32_t m = -std::uint32_t(take);
    d0[i] = (s0[i] & m) | (w0 & ~m);
    if constexpr (Planes == 3) {
      d1[i] = (s1[i] & m) | ((Over ? u1[i] : d1[i]) & ~m);
      d2[i] = (s2[i] & m) | ((Over ? u2[i] : d2[i]) & ~m);
    }
    dd[i] = (m != 0u) ? s : d;
  }
}

// Any other plane count (no image type has one): pixel by pixel.
void composite_generic(float* dd, std::uint32_t* dp, std::size_t ds, const float* sd,
                       const std::uint32_t* sp, std::size_t ss, std::size_t count, int planes) {
  for (std::size_t i = 0; i < count; ++i) {
    bool take = sd[i] < dd[i];
    if (sd[i] == dd[i]) {
      for (int k = 0; k < planes; ++k) {
        const std::uint32_t s = sp[k * ss + i], d = dp[k * ds + i];
        if (s != d) {
          take = s < d;
          break;
        }
      }
    }
    if (!take) continue;
    dd[i] = sd[i];
    for (int k = 0; k < planes; ++k) dp[k * ds + i] = sp[k * ss + i];
  }
}

void composite_dispatch(PixelsRef dst, PixelsCRef src, std::size_t count, int planes) {
  switch (planes) {
    case 1:
      composite_fixed<1, false>(dst.depth, dst.payload, dst.plane_stride, nullptr, nullptr, 0,
                                src.depth, src.payload, src.plane_stride, count);
      break;
    case 3:
      composite_fixed<3, false>(dst.depth, dst.payload, dst.plane_stride, nullptr, nullptr, 0,
                                src.depth, src.payload, src.plane_stride, count);
      break;
    default:
      composite_generic(dst.depth, dst.payload, dst.plane_stride, src.depth, src.payload,
                        src.plane_stride, count, planes);
  }
}

void composite_over_dispatch(PixelsRef dst, PixelsCRef under, PixelsCRef src, std::size_t count,
                             int planes) {
  switch (planes) {
    case 1:
      composite_fixed<1, true>(dst.depth, dst.payload, dst.plane_stride, under.depth, under.payload,
                               under.plane_stride, src.depth, src.payload, src.plane_stride, count);
      break;
    case 3:
      composite_fixed<3, true>(dst.depth, dst.payload, dst.plane_stride, under.depth, under.payload,
                               under.plane_stride, src.depth, src.payload, src.plane_stride, count);
      break;
    default:
      copy_pixels(dst, under, count, planes);
      composite_generic(dst.depth, dst.payload, dst.plane_stride, src.depth, src.payload,
                        src.plane_stride, count, planes);
  }
}

}  // namespace

void composite_into(PixelsRef dst, PixelsCRef src, std::size_t count, int planes,
                    bool /*src_wins_ties*/) {
  if (count == 0) return;
  composite_dispatch(dst, src, count, planes);
}

void composite_over(PixelsRef dst, PixelsCRef under, PixelsCRef src, std::size_t count, int planes,
                    bool /*src_wins_ties*/) {
  if (count == 0) return;
  composite_over_dispatch(dst, under, src, count, planes);
}

void copy_pixels(PixelsRef dst, PixelsCRef src, std::size_t count, int planes) {
  if (count == 0) return;
  std::memcpy(dst.depth, src.depth, count * sizeof(float));
  for (int k = 0; k < planes; ++k) {
    std::memcpy(dst.payload + k * dst.plane_stride, src.payload + k * src.plane_stride,
                count * sizeof(std::uint32_t));
  }
}

void fill_background(PixelsRef dst, std::size_t count, int planes) {
  std::fill_n(dst.depth, count, kBackgroundDepth);
  for (int k = 0; k < planes; ++k) std::fill_n(dst.payload + k * dst.plane_stride, count, 0u);
}

}  // namespace cinesched
