#include "render/image.hpp"

namespace cinesched {

std::string_view to_string(ImageType type) {
  return type == ImageType::static_color ? "static" : "explorable";
}

int payload_planes(ImageType type) { return type == ImageType::static_color ? 1 : 3; }

std::size_t image_bytes(ImageType type, int width, int height) {
  return std::size_t(width) * std::size_t(height) * sizeof(float) * (1 + payload_planes(type));
}

Image::Image(ImageType type, int width, int height)
    : type_(type),
      width_(width),
      height_(height),
      depth_(std::size_t(width) * height, kBackgroundDepth),
      payload_(std::size_t(width) * height * payload_planes(type), 0u) {}

std::span<std::uint32_t> Image::plane(int k) {
  return std::span(payload_).subspan(std::size_t(k) * pixels(), pixels());
}

std::span<const std::uint32_t> Image::plane(int k) const {
  return std::span(payload_).subspan(std::size_t(k) * pixels(), pixels());
}

}  // namespace cinesched
