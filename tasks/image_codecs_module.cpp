// libcinesched_codecs: every use of OpenImageIO, in a module that a rank
// loads on its first OpenEXR file or first read (tasks/image_codecs.hpp), so
// that ranks that write none, or only PNG, never map OpenImageIO and its ~250
// libraries. It encodes and decodes in memory; files are tasks/image_files'.
#include <OpenImageIO/imageio.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "render/normal_encoding.hpp"
#include "tasks/exr_encoder.hpp"
#include "tasks/image_codecs.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> channel_names(ImageType type) {
  if (type == ImageType::static_color) return {"R", "G", "B", "A", "Z"};
  return {"Z", "scalar", "normal_u", "normal_v"};
}

[[noreturn]] void fail(const fs::path& file, const std::string& why) {
  throw std::runtime_error(file.string() + ": " + why);
}

std::vector<unsigned char> encode_explorable(const Image& image) {
  return encode_explorable_exr(image);
}

Image read_image(const std::filesystem::path& path, ImageType type) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in)
    throw std::runtime_error("cannot read image '" + path.string() + "': " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image image;
  if (type == ImageType::static_color) {
    image = Image(type, spec.width, spec.height);
    if (spec.nchannels != 4) throw std::runtime_error(path.string() + ": expected 4 channels");
    // A truncated file opens and fails only here.
    if (!in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, image.plane(0).data()))
      throw std::runtime_error("cannot read image '" + path.string() + "': " + in->geterror());
    // A PNG has no depth: mark covered pixels as such so tests can compare coverage.
    auto color = image.plane(0);
    auto depth = image.depth();
    for (std::size_t i = 0; i < image.pixels(); ++i) depth[i] = color[i] ? 0.0f : kBackgroundDepth;
    return image;
  }
  if (spec.nchannels != 5) throw std::runtime_error(path.string() + ": expected 5 channels");
  // The data window holds the covered pixels; the rest of the display window
  // is background (tasks/exr_encoder.hpp).
  const PixelRect box{spec.x - spec.full_x, spec.y - spec.full_y, spec.x - spec.full_x + spec.width,
                      spec.y - spec.full_y + spec.height};
  image = Image(type, spec.full_width, spec.full_height);
  if (!PixelRect{0, 0, spec.full_width, spec.full_height}.contains(box))
    throw std::runtime_error(path.string() + ": data window outside the display window");
  std::vector<float> pixels(std::size_t(spec.width) * spec.height * 5);
  if (!in->read_image(0, 0, 0, 5, OIIO::TypeDesc::FLOAT, pixels.data()))
    throw std::runtime_error("cannot read image '" + path.string() + "': " + in->geterror());
  auto depth = image.depth();
  auto scalar = image.plane(0), nu = image.plane(1), nv = image.plane(2);
  const float* p = pixels.data();
  for (int y = box.y0; y < box.y1; ++y) {
    for (int x = box.x0; x < box.x1; ++x, p += 5) {
      const std::size_t i = std::size_t(y) * image.width() + x;
      depth[i] = p[0];
      if (p[0] == kBackgroundDepth) continue;
      scalar[i] = std::bit_cast<std::uint32_t>(p[1]);
      Octahedral e = encode_octahedral(Vec3{p[2], p[3], p[4]});
      nu[i] = std::bit_cast<std::uint32_t>(e.u);
      nv[i] = std::bit_cast<std::uint32_t>(e.v);
    }
  }
  return image;
}

std::vector<unsigned char> encode_subimage_exr(const Image& image) {
  const std::vector<std::string> names = channel_names(image.type());
  const int nch = int(names.size());
  OIIO::ImageSpec spec(image.width(), image.height(), nch, OIIO::TypeDesc::FLOAT);
  spec.channelnames = names;
  spec.z_channel = image.type() == ImageType::static_color ? 4 : 0;
  spec.alpha_channel = image.type() == ImageType::static_color ? 3 : -1;
  // Run-length: lossless and 7x faster than zip on these images (37 against
  // 274 ms at 1024x1024), for files 1.5x as large; the background is long runs.
  spec.attribute("compression", "rle");
  std::vector<float> data(image.pixels() * std::size_t(nch));
  for (std::size_t p = 0; p < image.pixels(); ++p) {
    float* px = data.data() + p * nch;
    if (image.type() == ImageType::static_color) {
      const std::uint32_t rgba = image.plane(0)[p];
      // Bytes as float / 255: exact both ways, and what other tools expect.
      for (int c = 0; c < 4; ++c) px[c] = float((rgba >> (8 * c)) & 0xFFu) / 255.0f;
      px[4] = image.depth()[p];
    } else {
      px[0] = image.depth()[p];
      for (int k = 0; k < 3; ++k) px[1 + k] = std::bit_cast<float>(image.plane(k)[p]);
    }
  }
  return encode_with_oiio("subimage.exr", spec, OIIO::TypeDesc::FLOAT, data.data());
}

Image read_subimage_exr(const fs::path& file) {
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) fail(file, OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  auto channel = [&](const char* name) {
    for (int c = 0; c < spec.nchannels; ++c) {
      if (spec.channelnames[c] == name) return c;
    }
    return -1;
  };
  const ImageType type = channel("scalar") >= 0 ? ImageType::explorable : ImageType::static_color;
  std::vector<int> order;  // file channel of each of our channels
  for (const std::string& n : channel_names(type)) {
    order.push_back(channel(n.c_str()));
    if (order.back() < 0) fail(file, "missing channel " + n);
  }
  std::vector<float> data(std::size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data())) {
    fail(file, in->geterror());
  }
  Image image(type, spec.width, spec.height);
  for (std::size_t p = 0; p < image.pixels(); ++p) {
    const float* px = data.data() + p * spec.nchannels;
    if (type == ImageType::static_color) {
      std::uint32_t rgba = 0;
      for (int c = 0; c < 4; ++c) {
        rgba |= std::uint32_t(std::lround(px[order[c]] * 255.0f)) << (8 * c);
      }
      image.plane(0)[p] = rgba;
      image.depth()[p] = px[order[4]];
    } else {
      image.depth()[p] = px[order[0]];
      for (int k = 0; k < 3; ++k)
        image.plane(k)[p] = std::bit_cast<std::uint32_t>(px[order[1 + k]]);
    }
  }
  return image;
}

constexpr ImageCodecs kCodecs{encode_explorable, read_image, encode_subimage_exr,
                              read_subimage_exr};

}  // namespace
}  // namespace cinesched

extern "C" const cinesched::ImageCodecs* cinesched_image_codecs_v2() { return &cinesched::kCodecs; }
