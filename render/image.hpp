#pragma once
/// @brief Image: a sub-image or final image as planes of 32-bit values.
///
/// Header-only, so that the compositor uses it without linking the renderer.
///
/// Plane 0 is always depth (float, distance along the primary ray; +inf marks
/// background so compositing and run-length encoding can skip it). The payload
/// planes follow, each one 32-bit word per pixel, stored plane after plane
/// (structure of arrays) so that one vectorised kernel composites any type:
///   static:     color  (RGBA8 packed, R in the low byte)         -> 32 bits saved
///   explorable: scalar (float), normal_u, normal_v (float, octahedral
///               encoding of the unit normal, see render/normal_encoding.hpp)
///               -> with depth, 128 bits per pixel
#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

namespace cinesched {

enum class ImageType { static_color, explorable };

/// "static" or "explorable": the spelling used by the CLI, run.json and data.csv.
inline std::string_view to_string(ImageType type) {
  return type == ImageType::static_color ? "static" : "explorable";
}
/// Number of 32-bit payload planes after depth: 1 for static, 3 for explorable.
inline int payload_planes(ImageType type) { return type == ImageType::static_color ? 1 : 3; }
/// Bytes an image of this type and size occupies in memory (depth + payload).
inline std::size_t image_bytes(ImageType type, int width, int height) {
  return std::size_t(width) * std::size_t(height) * sizeof(float) * (1 + payload_planes(type));
}

inline constexpr float kBackgroundDepth = std::numeric_limits<float>::infinity();

/// Pixels [x0, x1) x [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  bool contains(const PixelRect& r) const {
    return r.empty() || (x0 <= r.x0 && r.x1 <= x1 && y0 <= r.y0 && r.y1 <= y1);
  }
  /// Its pixels' indices in an image `width` wide, row after row: the
  /// smallest [first, last) holding them all; (0, 0) if empty.
  std::pair<std::size_t, std::size_t> span(int width) const {
    if (empty()) return {0, 0};
    return {std::size_t(y0) * width + x0, std::size_t(y1 - 1) * width + x1};
  }
  friend bool operator==(const PixelRect&, const PixelRect&) = default;
};

/// An image also knows a rectangle outside which every pixel is background
/// (written()), so that reset() clears only what was written: a rank renders
/// its block's footprint, often a small part of the frame or none of it, and
/// clearing the whole frame again for every image cost more than tracing a
/// footprint (1.4 ms for a static 1024^2 image). Writing through depth() or
/// plane() widens the rectangle to the whole image; only a writer that knows
/// where it wrote narrows it (background_outside()).
class Image {
 public:
  Image() = default;
  /// An image of background pixels: depth +inf, payload 0.
  Image(ImageType type, int width, int height)
      : type_(type),
        width_(width),
        height_(height),
        depth_(std::size_t(width) * height, kBackgroundDepth),
        payload_(std::size_t(width) * height * payload_planes(type), 0u) {}

  ImageType type() const { return type_; }
  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t pixels() const { return depth_.size(); }
  int planes() const { return payload_planes(type_); }
  std::size_t bytes() const { return image_bytes(type_, width_, height_); }
  /// Turns this image into a background image of the given shape, reusing
  /// its memory where it is large enough (see tasks/image_pool.hpp). An image
  /// of the same shape has only its written() rectangle cleared.
  void reset(ImageType type, int width, int height) {
    if (type == type_ && width == width_ && height == height_) {
      clear(written_);
    } else {
      type_ = type;
      width_ = width;
      height_ = height;
      depth_.assign(std::size_t(width) * height, kBackgroundDepth);
      payload_.assign(std::size_t(width) * height * payload_planes(type), 0u);
    }
    written_ = {};
  }
  /// Makes the pixels of `r` (clipped to the image) background. written() is
  /// unchanged: it is a bound, not the exact set.
  void clear(PixelRect r) {
    r = {std::max(r.x0, 0), std::max(r.y0, 0), std::min(r.x1, width_), std::min(r.y1, height_)};
    if (r.empty()) return;
    const std::size_t n = std::size_t(r.x1 - r.x0);
    for (int y = r.y0; y < r.y1; ++y) {
      const std::size_t first = std::size_t(y) * width_ + r.x0;
      std::fill_n(depth_.begin() + first, n, kBackgroundDepth);
      for (int k = 0; k < planes(); ++k)
        std::fill_n(payload_.begin() + (k * pixels() + first), n, 0u);
    }
  }
  /// A rectangle outside which every pixel is background.
  PixelRect written() const { return written_; }
  /// written() as pixel indices in row order: [first, last) holds every
  /// pixel that is not background; (0, 0) if none is.
  std::pair<std::size_t, std::size_t> written_span() const { return written_.span(width_); }
  /// For a writer that knows it wrote only inside `r` since the image was
  /// last background outside it, e.g. after reset() or clear(written()).
  /// Narrowing it wrongly leaves stale pixels in the next reset() image.
  void background_outside(PixelRect r) { written_ = r; }
  /// Bytes its planes have room for.
  std::size_t capacity_bytes() const {
    return depth_.capacity() * sizeof(float) + payload_.capacity() * sizeof(std::uint32_t);
  }

  /// Writable planes: written() becomes the whole image.
  std::span<float> depth() {
    written_ = whole();
    return depth_;
  }
  std::span<const float> depth() const { return depth_; }
  /// Payload plane k (0-based, after depth).
  std::span<std::uint32_t> plane(int k) {
    written_ = whole();
    return std::span(payload_).subspan(std::size_t(k) * pixels(), pixels());
  }
  std::span<const std::uint32_t> plane(int k) const {
    return std::span(payload_).subspan(std::size_t(k) * pixels(), pixels());
  }

  /// Pixel (x, y) of a static image, row 0 at the top: its colour as
  /// {R, G, B, A} bytes (plane 0 holds them packed, R in the low byte).
  std::array<std::uint8_t, 4> rgba(int x, int y) const {
    const std::uint32_t c = plane(0)[std::size_t(y) * width_ + x];
    return {std::uint8_t(c), std::uint8_t(c >> 8), std::uint8_t(c >> 16), std::uint8_t(c >> 24)};
  }
  /// A static image's colours, 4 bytes per pixel (R, G, B, A) row after row
  /// from the top: what PNG writers and image viewers take.
  std::vector<std::uint8_t> rgba() const {
    const std::span<const std::uint32_t> colour = plane(0);
    std::vector<std::uint8_t> bytes(4 * colour.size());
    for (std::size_t i = 0; i < colour.size(); ++i)
      for (int c = 0; c < 4; ++c) bytes[4 * i + c] = std::uint8_t(colour[i] >> (8 * c));
    return bytes;
  }
  /// Pixel (x, y) of an explorable image: its scalar (0 on background).
  float scalar(int x, int y) const {
    return std::bit_cast<float>(plane(0)[std::size_t(y) * width_ + x]);
  }

  /// Same type, size and pixels (written() is a bound, not content).
  friend bool operator==(const Image& a, const Image& b) {
    return a.type_ == b.type_ && a.width_ == b.width_ && a.height_ == b.height_ &&
           a.depth_ == b.depth_ && a.payload_ == b.payload_;
  }

 private:
  PixelRect whole() const { return {0, 0, width_, height_}; }

  ImageType type_ = ImageType::static_color;
  int width_ = 0;
  int height_ = 0;
  std::vector<float> depth_;
  std::vector<std::uint32_t> payload_;  // planes() * pixels() words
  PixelRect written_;                   // empty: all background
};

}  // namespace cinesched
