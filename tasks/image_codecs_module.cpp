// libcinesched_codecs: every use of OpenImageIO, in a module that a rank
// loads on its first image file (tasks/image_codecs.hpp), so that ranks
// that never write one never map OpenImageIO and its ~250 libraries.
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "render/normal_encoding.hpp"
#include "tasks/image_codecs.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

// Writes all of `bytes` to `fd`; false with errno set if the system refused
// any of them (a full disk: ENOSPC; a file size limit: EFBIG).
bool write_all(int fd, const unsigned char* bytes, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, bytes, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    bytes += n;
    size -= std::size_t(n);
  }
  return true;
}

// Encodes in memory, then writes the file with every error checked:
// OpenImageIO's own file output does not report a short write, so a full
// disk left truncated images behind that looked written (PNG, 2026-12-12).
// Atomic: a temporary name, renamed once complete.
void write_pixels(const std::filesystem::path& path, const OIIO::ImageSpec& spec,
                  const void* pixels) {
  std::vector<unsigned char> encoded;
  OIIO::Filesystem::IOVecOutput memory(encoded);
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out || !out->supports("ioproxy")) {
    throw std::runtime_error("cannot write image '" + path.string() + "': " +
                             (out ? "its writer cannot encode to memory" : OIIO::geterror()));
  }
  // The write task's own thread does the work: what runs in parallel is the
  // scheduler's choice, and a hidden pool would take cores from other ranks.
  out->threads(1);
  out->set_ioproxy(&memory);
  if (!out->open(path.string(), spec) || !out->write_image(spec.format, pixels) || !out->close()) {
    throw std::runtime_error("cannot write image '" + path.string() + "': " + out->geterror());
  }
  auto tmp = path;
  tmp.replace_filename("." + path.stem().string() + ".partial" + path.extension().string());
  int error = 0;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = errno;
  } else {
    if (!write_all(fd, encoded.data(), encoded.size())) error = errno;
    if (::close(fd) != 0 && error == 0) error = errno;
  }
  if (error != 0) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error("cannot write image '" + path.string() + "': " + std::strerror(error));
  }
  std::filesystem::rename(tmp, path);
}

std::vector<std::string> channel_names(ImageType type) {
  if (type == ImageType::static_color) return {"R", "G", "B", "A", "Z"};
  return {"Z", "scalar", "normal_u", "normal_v"};
}

[[noreturn]] void fail(const fs::path& file, const std::string& why) {
  throw std::runtime_error(file.string() + ": " + why);
}

void write_image(const Image& image, const std::filesystem::path& path) {
  const int w = image.width(), h = image.height();
  if (image.type() == ImageType::static_color) {
    // Plane 0 is RGBA8 with R in the low byte: on a little-endian machine the
    // words are already the RGBA byte sequence PNG wants.
    static_assert(std::endian::native == std::endian::little);
    OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT8);
    // In situ writing sits on the critical path of a run. zlib level 1 and
    // the Up filter alone (libpng otherwise tries every filter on every
    // row): 15 against 28 ms for a 1024x1024 image of ours, files within a
    // few per cent of the size (docs/PERFORMANCE.md, "Writing images").
    spec.attribute("png:compressionLevel", 1);
    spec.attribute("png:filter", 0x20);  // PNG_FILTER_UP
    write_pixels(path, spec, image.plane(0).data());
    return;
  }
  OIIO::ImageSpec spec(w, h, 5, OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"Z", "scalar", "N.X", "N.Y", "N.Z"};
  spec.z_channel = 0;
  spec.alpha_channel = -1;
  // Run-length: lossless and 7x faster than zip on these images (37 against
  // 274 ms at 1024x1024), for files 1.5x as large; the background is long runs.
  spec.attribute("compression", "rle");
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

Image read_image(const std::filesystem::path& path, ImageType type) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in)
    throw std::runtime_error("cannot read image '" + path.string() + "': " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image image(type, spec.width, spec.height);
  if (type == ImageType::static_color) {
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
  std::vector<float> pixels(image.pixels() * 5);
  if (!in->read_image(0, 0, 0, 5, OIIO::TypeDesc::FLOAT, pixels.data()))
    throw std::runtime_error("cannot read image '" + path.string() + "': " + in->geterror());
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

void write_subimage_exr(const fs::path& file, const Image& image) {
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
  write_pixels(file, spec, data.data());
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

constexpr ImageCodecs kCodecs{write_image, read_image, write_subimage_exr, read_subimage_exr};

}  // namespace
}  // namespace cinesched

extern "C" const cinesched::ImageCodecs* cinesched_image_codecs_v1() { return &cinesched::kCodecs; }
