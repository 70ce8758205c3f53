#include "tasks/image_files.hpp"

#include <OpenImageIO/imageio.h>

#include <bit>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "render/normal_encoding.hpp"

namespace cinesched {
namespace {

void write_pixels(const std::filesystem::path& path, const OIIO::ImageSpec& spec,
                  const void* pixels) {
  // The temporary keeps the extension so OpenImageIO picks the right format.
  auto tmp = path;
  tmp.replace_filename("." + path.stem().string() + ".partial" + path.extension().string());
  auto out = OIIO::ImageOutput::create(tmp.string());
  // The write task's own thread does the work: what runs in parallel is the
  // scheduler's choice, and a hidden pool would take cores from other ranks.
  if (out) out->threads(1);
  if (!out || !out->open(tmp.string(), spec) || !out->write_image(spec.format, pixels) ||
      !out->close()) {
    std::string why = out ? out->geterror() : OIIO::geterror();
    std::filesystem::remove(tmp);
    throw std::runtime_error("cannot write image '" + path.string() + "': " + why);
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace

std::string_view image_file_extension(ImageType type) {
  return type == ImageType::static_color ? "png" : "exr";
}

void write_image_file(const Image& image, const std::filesystem::path& path) {
  const int w = image.width(), h = image.height();
  if (image.type() == ImageType::static_color) {
    // Plane 0 is RGBA8 with R in the low byte: on a little-endian machine the
    // words are already the RGBA byte sequence PNG wants.
    static_assert(std::endian::native == std::endian::little);
    OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT8);
    // zlib level 1: several times faster than the default for little larger
    // files, and in situ writing sits on the critical path of a run.
    spec.attribute("png:compressionLevel", 1);
    write_pixels(path, spec, image.plane(0).data());
    return;
  }
  OIIO::ImageSpec spec(w, h, 5, OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"Z", "scalar", "N.X", "N.Y", "N.Z"};
  spec.z_channel = 0;
  spec.alpha_channel = -1;
  spec.attribute("compression", "zip");
  std::vector<float> pixels(std::size_t(w) * h * 5);
  auto depth = image.depth();
  auto scalar = image.plane(0), nu = image.plane(1), nv = image.plane(2);
  for (std::size_t i = 0; i < image.pixels(); ++i) {
    float* p = &pixels[i * 5];
    p[0] = depth[i];
    if (depth[i] == kBackgroundDepth) {
      p[1] = p[2] = p[3] = p[4] = 0.0f;
      continue;
    }
    p[1] = std::bit_cast<float>(scalar[i]);
    Vec3 n = decode_octahedral({std::bit_cast<float>(nu[i]), std::bit_cast<float>(nv[i])});
    p[2] = n.x;
    p[3] = n.y;
    p[4] = n.z;
  }
  write_pixels(path, spec, pixels.data());
}

Image read_image_file(const std::filesystem::path& path, ImageType type) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in)
    throw std::runtime_error("cannot read image '" + path.string() + "': " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image image(type, spec.width, spec.height);
  if (type == ImageType::static_color) {
    if (spec.nchannels != 4) throw std::runtime_error(path.string() + ": expected 4 channels");
    in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, image.plane(0).data());
    // A PNG has no depth: mark covered pixels as such so tests can compare coverage.
    auto color = image.plane(0);
    auto depth = image.depth();
    for (std::size_t i = 0; i < image.pixels(); ++i) depth[i] = color[i] ? 0.0f : kBackgroundDepth;
    return image;
  }
  if (spec.nchannels != 5) throw std::runtime_error(path.string() + ": expected 5 channels");
  std::vector<float> pixels(image.pixels() * 5);
  in->read_image(0, 0, 0, 5, OIIO::TypeDesc::FLOAT, pixels.data());
  auto depth = image.depth();
  auto scalar = image.plane(0), nu = image.plane(1), nv = image.plane(2);
  for (std::size_t i = 0; i < image.pixels(); ++i) {
    const float* p = &pixels[i * 5];
    depth[i] = p[0];
    if (p[0] == kBackgroundDepth) continue;
    scalar[i] = std::bit_cast<std::uint32_t>(p[1]);
    Octahedral e = encode_octahedral(Vec3{p[2], p[3], p[4]});
    nu[i] = std::bit_cast<std::uint32_t>(e.u);
    nv[i] = std::bit_cast<std::uint32_t>(e.v);
  }
  return image;
}

}  // namespace cinesched
