// The image files: our PNG encoder (tasks/png_encoder.hpp) decoded by
// libpng through OpenImageIO pixel for pixel and passed by pngcheck; the
// explorable OpenEXR files over the covered data window, read back whole.
#include <gtest/gtest.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <bit>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "render/normal_encoding.hpp"
#include "tasks/image_files.hpp"
#include "tasks/png_encoder.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

class ImageFiles : public testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / ("cinesched_image_files_" + std::to_string(::getpid()) + "_" +
                                     testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// Like a render: background (0) around a shaded blob, some noise and a few
// exact repeats, so that every filter and deflate's matches are exercised.
std::vector<std::uint32_t> test_pixels(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(0, 7);
  std::vector<std::uint32_t> px(std::size_t(w) * h, 0u);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double dx = (x - 0.45 * w) / (0.3 * w + 1), dy = (y - 0.55 * h) / (0.35 * h + 1);
      if (dx * dx + dy * dy > 1.0) continue;
      const int shade = int(255 * (1.0 - 0.6 * (dx * dx + dy * dy)));
      const std::uint32_t r = std::uint32_t(std::min(255, shade + noise(rng)));
      const std::uint32_t g = std::uint32_t((x * 7 + y * 3) & 0xff);
      const std::uint32_t b = std::uint32_t(255 - shade);
      px[std::size_t(y) * w + x] = r | g << 8 | b << 16 | 0xffu << 24;
    }
  }
  return px;
}

void write_bytes(const fs::path& file, const std::vector<unsigned char>& bytes) {
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  ASSERT_TRUE(out.good()) << file;
}

// Decoded by libpng through OpenImageIO: its pixels, as RGBA words.
std::vector<std::uint32_t> decode_with_libpng(const fs::path& file, int w, int h) {
  // The file's own samples: OpenImageIO would otherwise premultiply by alpha.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(file.string(), &config);
  EXPECT_TRUE(in) << OIIO::geterror();
  if (!in) return {};
  EXPECT_STREQ(in->format_name(), "png");
  EXPECT_EQ(in->spec().width, w);
  EXPECT_EQ(in->spec().height, h);
  EXPECT_EQ(in->spec().nchannels, 4);
  std::vector<std::uint32_t> px(std::size_t(w) * h);
  EXPECT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, px.data())) << in->geterror();
  return px;
}

void expect_pngcheck_passes(const fs::path& file) {
  const std::string cmd = std::string(CINESCHED_PNGCHECK) + " -q '" + file.string() + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST_F(ImageFiles, PngEncoderIsReadPixelForPixelByLibpngAndPassesPngcheck) {
  const std::pair<int, int> sizes[] = {{1, 1}, {3, 7}, {64, 48}, {257, 129}};
  for (const auto& [w, h] : sizes) {
    const std::vector<std::uint32_t> px = test_pixels(w, h, unsigned(w * 1000 + h));
    for (PngFilter f : {PngFilter::none, PngFilter::sub, PngFilter::up, PngFilter::average,
                        PngFilter::paeth, PngFilter::adaptive}) {
      for (int level : {0, 1, 6, 12}) {
        for (bool key : {true, false}) {
          SCOPED_TRACE(testing::Message() << w << "x" << h << " filter " << int(f) << " level "
                                          << level << " colour key " << key);
          const fs::path file = dir_ / "image.png";
          const std::vector<unsigned char> png = encode_png_rgba8(px, w, h, {f, level, key});
          // Background 0 and opaque colours: RGB with the tRNS key when allowed.
          EXPECT_EQ(int(png.at(25)), key ? 2 : 6) << "IHDR colour type";
          write_bytes(file, png);
          EXPECT_EQ(decode_with_libpng(file, w, h), px);
          expect_pngcheck_passes(file);
        }
      }
    }
  }
}

// Pixels RGB with a black colour key cannot hold: an opaque black one, one
// half transparent, one transparent but not black. Each alone makes the file RGBA.
TEST_F(ImageFiles, PngEncoderWritesRgbaWhenTheColourKeyWouldChangeAPixel) {
  for (const std::uint32_t odd : {0xff000000u, 0x80402010u, 0x00102030u}) {
    SCOPED_TRACE(testing::Message() << std::hex << odd);
    std::vector<std::uint32_t> px = test_pixels(64, 48, 3);
    px[64 * 24 + 20] = odd;
    const std::vector<unsigned char> png = encode_png_rgba8(px, 64, 48);
    EXPECT_EQ(int(png.at(25)), 6) << "IHDR colour type";
    const fs::path file = dir_ / "image.png";
    write_bytes(file, png);
    EXPECT_EQ(decode_with_libpng(file, 64, 48), px);
    expect_pngcheck_passes(file);
  }
}

TEST_F(ImageFiles, PngEncoderRefusesBadArguments) {
  const std::vector<std::uint32_t> px(12, 0u);
  EXPECT_THROW(encode_png_rgba8(px, 4, 4), std::invalid_argument);
  EXPECT_THROW(encode_png_rgba8(px, 0, 12), std::invalid_argument);
  EXPECT_THROW(encode_png_rgba8(px, 4, 3, {PngFilter::up, 13}), std::invalid_argument);
  EXPECT_THROW(encode_png_rgba8(px, 4, 3, {PngFilter(9), 1}), std::invalid_argument);
}

TEST_F(ImageFiles, StaticImageFileIsOurPngReadBackPixelForPixel) {
  Image image(ImageType::static_color, 200, 150);
  const std::vector<std::uint32_t> px = test_pixels(200, 150, 7);
  std::ranges::copy(px, image.plane(0).begin());
  const fs::path file = dir_ / "view.png";
  write_image_file(image, file);
  EXPECT_EQ(decode_with_libpng(file, 200, 150), px);
  expect_pngcheck_passes(file);
  const Image back = read_image_file(file, ImageType::static_color);
  EXPECT_TRUE(std::ranges::equal(back.plane(0), image.plane(0)));
}

// An explorable image covered inside `box` only, as a render leaves it.
Image explorable_in(int w, int h, PixelRect box) {
  Image image(ImageType::explorable, w, h);
  auto depth = image.depth();
  for (int y = box.y0; y < box.y1; ++y) {
    for (int x = box.x0; x < box.x1; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      // A hole in the middle row: not every pixel of the box is covered.
      if (y == (box.y0 + box.y1) / 2 && x % 3 == 0) continue;
      depth[i] = 1.0f + 0.01f * float(x) + 0.02f * float(y);
      image.plane(0)[i] = std::bit_cast<std::uint32_t>(float(x * y) / 7.0f);
      const Vec3 n{float(x - w / 2), float(y - h / 2), -float(w) / 3};
      const Octahedral e = encode_octahedral(n);
      image.plane(1)[i] = std::bit_cast<std::uint32_t>(e.u);
      image.plane(2)[i] = std::bit_cast<std::uint32_t>(e.v);
    }
  }
  return image;
}

Vec3 normal_at(const Image& image, std::size_t i) {
  return decode_octahedral(
      {std::bit_cast<float>(image.plane(1)[i]), std::bit_cast<float>(image.plane(2)[i])});
}

TEST_F(ImageFiles, ExplorableFileHoldsTheCoveredWindowAndReadsBackWhole) {
  const int w = 120, h = 90;
  const PixelRect box{30, 20, 90, 65};  // a third of the frame's pixels
  const Image image = explorable_in(w, h, box);
  const fs::path file = dir_ / "view.exr";
  write_image_file(image, file);

  auto in = OIIO::ImageInput::open(file.string());
  ASSERT_TRUE(in) << OIIO::geterror();
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.full_x, 0);
  EXPECT_EQ(spec.full_y, 0);
  EXPECT_EQ(spec.full_width, w);
  EXPECT_EQ(spec.full_height, h);
  EXPECT_EQ((PixelRect{spec.x, spec.y, spec.x + spec.width, spec.y + spec.height}), box);
  EXPECT_EQ(spec.channelnames, (std::vector<std::string>{"Z", "scalar", "N.X", "N.Y", "N.Z"}));
  EXPECT_EQ(spec.channelformat(0), OIIO::TypeDesc::FLOAT);
  EXPECT_EQ(spec.channelformat(1), OIIO::TypeDesc::FLOAT);
  for (int c = 2; c < 5; ++c) EXPECT_EQ(spec.channelformat(c), OIIO::TypeDesc::HALF);
  in.reset();

  // OpenImageIO's own reading to the display window: zeros outside the data window.
  OIIO::ImageBuf buf(file.string());
  const OIIO::ImageBuf full = OIIO::ImageBufAlgo::crop(buf, buf.roi_full());
  ASSERT_FALSE(full.has_error()) << full.geterror();
  EXPECT_EQ(full.roi().width(), w);
  EXPECT_EQ(full.roi().height(), h);
  float px[5];
  full.getpixel(5, 5, px);
  for (float v : px) EXPECT_EQ(v, 0.0f);

  // Ours: the same image, background outside the window, depth and scalar
  // exact, normals within half floats' error.
  const Image back = read_image_file(file, ImageType::explorable);
  ASSERT_EQ(back.width(), w);
  ASSERT_EQ(back.height(), h);
  EXPECT_TRUE(std::ranges::equal(back.depth(), image.depth()));
  EXPECT_TRUE(std::ranges::equal(back.plane(0), image.plane(0)));
  double worst = 0;
  for (std::size_t i = 0; i < image.pixels(); ++i) {
    if (image.depth()[i] == kBackgroundDepth) {
      EXPECT_EQ(back.plane(1)[i], 0u);
      EXPECT_EQ(back.plane(2)[i], 0u);
      continue;
    }
    const Vec3 a = normal_at(image, i), b = normal_at(back, i);
    worst = std::max(worst, std::acos(std::min(1.0, double(a.x * b.x + a.y * b.y + a.z * b.z))));
  }
  // Half floats: 11 significant bits, 0.028 degrees at worst for unit vectors.
  EXPECT_LT(worst * 180 / M_PI, 0.05);
}

TEST_F(ImageFiles, ExplorableFileOfNoCoveredPixelReadsBackAsBackground) {
  const Image empty(ImageType::explorable, 40, 30);
  const fs::path file = dir_ / "empty.exr";
  write_image_file(empty, file);
  EXPECT_TRUE(read_image_file(file, ImageType::explorable) == empty);
}

}  // namespace
}  // namespace cinesched
