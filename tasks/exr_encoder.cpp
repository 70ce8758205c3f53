#include "tasks/exr_encoder.hpp"

#include <OpenImageIO/filesystem.h>

#include <Imath/half.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <stdexcept>

#include "render/normal_encoding.hpp"

namespace cinesched {

PixelRect covered_rect(const Image& image) {
  const PixelRect w = image.written();
  const int width = image.width();
  const auto depth = image.depth();
  PixelRect box{width, image.height(), 0, 0};
  for (int y = std::max(w.y0, 0); y < std::min(w.y1, image.height()); ++y) {
    const float* row = depth.data() + std::size_t(y) * width;
    int x0 = std::max(w.x0, 0), x1 = std::min(w.x1, width);
    while (x0 < x1 && row[x0] == kBackgroundDepth) ++x0;
    if (x0 == x1) continue;
    while (row[x1 - 1] == kBackgroundDepth) --x1;
    box = {std::min(box.x0, x0), std::min(box.y0, y), std::max(box.x1, x1), y + 1};
  }
  return box.empty() ? PixelRect{} : box;
}

std::vector<unsigned char> encode_with_oiio(const std::string& name, const OIIO::ImageSpec& spec,
                                            OIIO::TypeDesc format, const void* pixels) {
  std::vector<unsigned char> encoded;
  OIIO::Filesystem::IOVecOutput memory(encoded);
  auto out = OIIO::ImageOutput::create(name);
  if (!out || !out->supports("ioproxy")) {
    throw std::runtime_error("OpenImageIO cannot encode '" + name + "': " +
                             (out ? "its writer cannot encode to memory" : OIIO::geterror()));
  }
  // One thread for what OpenImageIO itself parallelises. OpenEXR still
  // compresses on its global pool (OpenImageIO's process-wide `exr_threads`,
  // the host's to set, not ours), so part of an EXR write's CPU time is on a
  // pool thread while the write task waits (docs/PERFORMANCE.md).
  out->threads(1);
  out->set_ioproxy(&memory);
  if (!out->open(name, spec) || !out->write_image(format, pixels) || !out->close()) {
    throw std::runtime_error("OpenImageIO cannot encode '" + name + "': " + out->geterror());
  }
  return encoded;
}

std::vector<unsigned char> encode_explorable_exr(const Image& image, const ExrOptions& options) {
  if (image.type() != ImageType::explorable)
    throw std::invalid_argument("encode_explorable_exr: not an explorable image");
  PixelRect box =
      options.data_window ? covered_rect(image) : PixelRect{0, 0, image.width(), image.height()};
  // OpenEXR has no empty data window: one background pixel stands for none.
  if (box.empty()) box = {0, 0, 1, 1};
  const int bw = box.x1 - box.x0, bh = box.y1 - box.y0;
  OIIO::ImageSpec spec(bw, bh, 5, OIIO::TypeDesc::FLOAT);
  spec.x = box.x0;
  spec.y = box.y0;
  spec.full_x = 0;
  spec.full_y = 0;
  spec.full_width = image.width();
  spec.full_height = image.height();
  spec.channelnames = {"Z", "scalar", "N.X", "N.Y", "N.Z"};
  if (options.half_normals) {
    spec.channelformats = {OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::FLOAT, OIIO::TypeDesc::HALF,
                           OIIO::TypeDesc::HALF, OIIO::TypeDesc::HALF};
  }
  spec.z_channel = 0;
  spec.alpha_channel = -1;
  spec.attribute("compression", options.compression);
  // The pixels in the file's own layout, converted here: OpenImageIO's
  // per-channel conversion of float to half cost more than the encoding.
  const std::size_t pixel_bytes = options.half_normals ? 2 * 4 + 3 * 2 : 5 * 4;
  std::vector<unsigned char> pixels(std::size_t(bw) * bh * pixel_bytes);
  const auto depth = image.depth();
  const auto scalar = image.plane(0), nu = image.plane(1), nv = image.plane(2);
  unsigned char* p = pixels.data();
  for (int y = box.y0; y < box.y1; ++y) {
    for (int x = box.x0; x < box.x1; ++x, p += pixel_bytes) {
      const std::size_t i = std::size_t(y) * image.width() + x;
      float z = depth[i], s = 0;
      Vec3 n{0, 0, 0};
      if (z != kBackgroundDepth) {
        s = std::bit_cast<float>(scalar[i]);
        n = decode_octahedral({std::bit_cast<float>(nu[i]), std::bit_cast<float>(nv[i])});
      }
      std::memcpy(p, &z, 4);
      std::memcpy(p + 4, &s, 4);
      if (options.half_normals) {
        const Imath::half h[3] = {Imath::half(n.x), Imath::half(n.y), Imath::half(n.z)};
        std::memcpy(p + 8, h, 6);
      } else {
        const float f[3] = {n.x, n.y, n.z};
        std::memcpy(p + 8, f, 12);
      }
    }
  }
  return encode_with_oiio("image.exr", spec, OIIO::TypeUnknown, pixels.data());
}

}  // namespace cinesched
