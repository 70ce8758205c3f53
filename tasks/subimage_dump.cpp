#include "tasks/subimage_dump.hpp"

#include <OpenImageIO/imageio.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

namespace cinesched {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> channel_names(ImageType type) {
  if (type == ImageType::static_color) return {"R", "G", "B", "A", "Z"};
  return {"Z", "scalar", "normal_u", "normal_v"};
}

std::string file_name(int rank, int id) {
  char name[64];
  std::snprintf(name, sizeof name, "rank%04d_image%04d.exr", rank, id);
  return name;
}

[[noreturn]] void fail(const fs::path& file, const std::string& why) {
  throw std::runtime_error(file.string() + ": " + why);
}

void write_exr(const fs::path& file, const Image& image) {
  const std::vector<std::string> names = channel_names(image.type());
  const int nch = int(names.size());
  OIIO::ImageSpec spec(image.width(), image.height(), nch, OIIO::TypeDesc::FLOAT);
  spec.channelnames = names;
  spec.z_channel = image.type() == ImageType::static_color ? 4 : 0;
  spec.alpha_channel = image.type() == ImageType::static_color ? 3 : -1;
  spec.attribute("compression", "zip");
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
  auto out = OIIO::ImageOutput::create(file.string());
  if (!out) fail(file, "no OpenEXR writer: " + OIIO::geterror());
  if (!out->open(file.string(), spec) || !out->write_image(OIIO::TypeDesc::FLOAT, data.data()) ||
      !out->close()) {
    fail(file, out->geterror());
  }
}

}  // namespace

nlohmann::json write_subimage(const fs::path& dir, int rank, const Image& image, int id) {
  fs::create_directories(dir);
  const std::string name = file_name(rank, id);
  write_exr(dir / name, image);
  std::size_t active = 0;
  for (float d : image.depth()) active += d == kBackgroundDepth ? 0 : 1;
  return {{"image", id},
          {"file", name},
          {"type", std::string(to_string(image.type()))},
          {"width", image.width()},
          {"height", image.height()},
          {"active_pixels", active}};
}

void write_subimage_index(const fs::path& dir, int rank, const nlohmann::json& entries) {
  char name[32];
  std::snprintf(name, sizeof name, "rank%04d.json", rank);
  fs::create_directories(dir);
  std::ofstream json(dir / name);
  json << nlohmann::json{{"rank", rank}, {"images", entries}}.dump(1) << '\n';
  if (!json.flush()) fail(dir / name, "cannot write the index");
}

std::vector<fs::path> dump_subimages(const fs::path& dir, int rank,
                                     std::span<const Image* const> images,
                                     std::span<const int> ids) {
  if (images.size() != ids.size()) {
    throw std::invalid_argument("dump_subimages: " + std::to_string(images.size()) +
                                " images but " + std::to_string(ids.size()) + " ids");
  }
  std::vector<fs::path> files;
  nlohmann::json entries = nlohmann::json::array();
  for (std::size_t j = 0; j < images.size(); ++j) {
    entries.push_back(write_subimage(dir, rank, *images[j], ids[j]));
    files.push_back(dir / entries.back()["file"].get<std::string>());
  }
  write_subimage_index(dir, rank, entries);
  return files;
}

Image read_subimage(const fs::path& file) {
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

}  // namespace cinesched
