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
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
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
  /// its memory where it is large enough (see tasks/image_pool.hpp).
  void reset(ImageType type, int width, int height) {
    type_ = type;
    width_ = width;
    height_ = height;
    depth_.assign(std::size_t(width) * height, kBackgroundDepth);
    payload_.assign(std::size_t(width) * height * payload_planes(type), 0u);
  }
  /// Bytes its planes have room for.
  std::size_t capacity_bytes() const {
    return depth_.capacity() * sizeof(float) + payload_.capacity() * sizeof(std::uint32_t);
  }

  std::span<float> depth() { return depth_; }
  std::span<const float> depth() const { return depth_; }
  /// Payload plane k (0-based, after depth).
  std::span<std::uint32_t> plane(int k) {
    return std::span(payload_).subspan(std::size_t(k) * pixels(), pixels());
  }
  std::span<const std::uint32_t> plane(int k) const {
    return std::span(payload_).subspan(std::size_t(k) * pixels(), pixels());
  }

  friend bool operator==(const Image&, const Image&) = default;

 private:
  ImageType type_ = ImageType::static_color;
  int width_ = 0;
  int height_ = 0;
  std::vector<float> depth_;
  std::vector<std::uint32_t> payload_;  // planes() * pixels() words
};

}  // namespace cinesched
