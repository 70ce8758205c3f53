#include "tasks/subimage_dump.hpp"

#include "tasks/image_codecs.hpp"
#include "tasks/image_files.hpp"

#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

namespace cinesched {
namespace {

namespace fs = std::filesystem;

std::string file_name(int rank, int id) {
  char name[64];
  std::snprintf(name, sizeof name, "rank%04d_image%04d.exr", rank, id);
  return name;
}

[[noreturn]] void fail(const fs::path& file, const std::string& why) {
  throw std::runtime_error(file.string() + ": " + why);
}

}  // namespace

nlohmann::json write_subimage(const fs::path& dir, int rank, const Image& image, int id) {
  fs::create_directories(dir);
  const std::string name = file_name(rank, id);
  write_encoded_image(dir / name, image_codecs().encode_subimage_exr(image));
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

Image read_subimage(const fs::path& file) { return image_codecs().read_subimage_exr(file); }

}  // namespace cinesched
