// Sub-image dumps: what is written reads back bit for bit, and the index
// names every file.
#include <gtest/gtest.h>

#include <unistd.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "tasks/subimage_dump.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

Image random_image(ImageType type, int w, int h, unsigned seed) {
  Image image(type, w, h);
  std::mt19937 rng(seed);
  for (std::size_t p = 0; p < image.pixels(); ++p) {
    if (rng() % 4 == 0) continue;  // background keeps +inf and zero payload
    image.depth()[p] = float(rng() % 1000) / 7.0f;
    for (int k = 0; k < image.planes(); ++k) image.plane(k)[p] = rng();
  }
  return image;
}

TEST(SubimageDump, RoundTripsBothTypesAndIndexesThem) {
  const fs::path dir = fs::temp_directory_path() / ("cinesched_dump_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const Image a = random_image(ImageType::static_color, 37, 23, 1);
  const Image b = random_image(ImageType::explorable, 16, 9, 2);
  const Image* images[] = {&a, &b};
  const int ids[] = {4, 11};
  const auto files = dump_subimages(dir / "sub", 3, images, ids);
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0].filename(), "rank0003_image0004.exr");
  EXPECT_EQ(read_subimage(files[0]), a);
  EXPECT_EQ(read_subimage(files[1]), b);

  std::ifstream json(dir / "sub" / "rank0003.json");
  const auto index = nlohmann::json::parse(json);
  EXPECT_EQ(index["rank"], 3);
  ASSERT_EQ(index["images"].size(), 2u);
  EXPECT_EQ(index["images"][1]["file"], "rank0003_image0011.exr");
  EXPECT_EQ(index["images"][1]["type"], "explorable");
  std::size_t active = 0;
  for (float d : a.depth()) active += d == kBackgroundDepth ? 0 : 1;
  EXPECT_EQ(index["images"][0]["active_pixels"].get<std::size_t>(), active);
  fs::remove_all(dir);
}

TEST(SubimageDump, MismatchedIdsAndUnwritableDirectoryThrow) {
  const Image a(ImageType::static_color, 2, 2);
  const Image* images[] = {&a};
  EXPECT_THROW(dump_subimages(fs::temp_directory_path(), 0, images, {}), std::invalid_argument);
  EXPECT_THROW(read_subimage("/nonexistent/rank0000_image0000.exr"), std::runtime_error);
}

}  // namespace
}  // namespace cinesched
