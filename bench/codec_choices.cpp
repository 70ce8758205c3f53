// The encoder settings the codec module chose, measured against the others
// on a database's images, encoding into memory on one thread (what a write
// task does before its one write(2)):
//   PNG (the .png files): libpng through OpenImageIO at zlib level 1 with
//     the Up filter (the writer before libdeflate) beside our encoder on
//     libdeflate, every row filter at several levels, and the floor:
//     libdeflate alone on the filtered rows, of the image and of its covered box.
//   OpenEXR (the .exr files): the whole frame in float (the writer before
//     data windows) beside the covered data window in float and with half
//     normals, every lossless compression, OpenEXR's threads off (1) and on
//     (as many as the hardware has); and the error of half normals.
//
//   codec_choices --db out/.../no-gather.cdb [--repeat 3] [--every 1]
//
// Per setting: ms/image = the sum over images of each image's median of
// --repeat encodes, over the images; KiB/image of the encoded files.
#include <Imath/half.h>
#include <OpenImageIO/imageio.h>
#include <libdeflate.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "bench/database_images.hpp"
#include "bench/median.hpp"
#include "render/normal_encoding.hpp"
#include "tasks/exr_encoder.hpp"
#include "tasks/image_codecs.hpp"
#include "tasks/png_encoder.hpp"

namespace {

namespace fs = std::filesystem;
using namespace cinesched;
using bench::median_ms;
using Encoder = std::function<std::vector<unsigned char>(const Image&)>;

struct Result {
  double ms = 0, kib = 0;
};

Result measure(const std::vector<Image>& images, int repeat, const Encoder& encode) {
  Result r;
  for (const Image& image : images) {
    std::size_t bytes = 0;
    r.ms += median_ms(repeat, [&] { bytes = encode(image).size(); });
    r.kib += double(bytes) / 1024;
  }
  r.ms /= double(images.size());
  r.kib /= double(images.size());
  return r;
}

// libdeflate alone (zlib container, no filtering) on each of `rows` at
// `level`: per row set the median of `repeat` runs, averaged over them.
Result deflate_only(const std::vector<std::vector<unsigned char>>& rows, int level, int repeat) {
  libdeflate_compressor* c = libdeflate_alloc_compressor(level);
  Result r;
  std::vector<unsigned char> out;
  for (const auto& raw : rows) {
    out.resize(libdeflate_zlib_compress_bound(c, raw.size()));
    std::size_t n = 0;
    r.ms += median_ms(repeat, [&] {
      n = libdeflate_zlib_compress(c, raw.data(), raw.size(), out.data(), out.size());
    });
    r.kib += double(n) / 1024;
  }
  libdeflate_free_compressor(c);
  r.ms /= double(rows.size());
  r.kib /= double(rows.size());
  return r;
}

// The image's rows (or those of its covered box) with the Up filter, as
// the encoder hands them to deflate.
std::vector<unsigned char> up_filtered(const Image& im, bool box_only) {
  PixelRect box{0, 0, im.width(), im.height()};
  if (box_only) {
    box = {im.width(), im.height(), 0, 0};
    for (int y = 0; y < im.height(); ++y) {
      for (int x = 0; x < im.width(); ++x) {
        if (im.plane(0)[std::size_t(y) * im.width() + x] == 0) continue;
        box = {std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x + 1),
               std::max(box.y1, y + 1)};
      }
    }
    if (box.empty()) box = {0, 0, 1, 1};
  }
  const auto* px = reinterpret_cast<const unsigned char*>(im.plane(0).data());
  const std::size_t stride = std::size_t(im.width()) * 4;
  std::vector<unsigned char> raw;
  for (int y = box.y0; y < box.y1; ++y) {
    raw.push_back(2);
    for (std::size_t b = std::size_t(box.x0) * 4; b < std::size_t(box.x1) * 4; ++b) {
      const unsigned char above = y > box.y0 ? px[(y - 1) * stride + b] : 0;
      raw.push_back((unsigned char)(px[y * stride + b] - above));
    }
  }
  return raw;
}

// The Up-filtered rows of the whole image with `channels` bytes per pixel
// (4: RGBA as written; 3: RGB, the alpha byte dropped), filter byte first.
std::vector<unsigned char> up_rows(const Image& im, int channels) {
  const auto* px = reinterpret_cast<const unsigned char*>(im.plane(0).data());
  const std::size_t w = std::size_t(im.width()), row = w * channels;
  std::vector<unsigned char> raw((row + 1) * std::size_t(im.height()));
  for (int y = 0; y < im.height(); ++y) {
    unsigned char* out = raw.data() + std::size_t(y) * (row + 1);
    *out++ = 2;
    const unsigned char* cur = px + std::size_t(y) * w * 4;
    for (std::size_t x = 0; x < w; ++x) {
      for (int c = 0; c < channels; ++c) {
        const unsigned char above = y > 0 ? cur[x * 4 + c - w * 4] : 0;
        *out++ = (unsigned char)(cur[x * 4 + c] - above);
      }
    }
  }
  return raw;
}

// What bounds any PNG encoder on libdeflate here: moving the image's bytes
// once (memcpy of its 4 bytes per pixel, into a kept buffer), the Up filter
// alone (the encoder's own pass), and libdeflate alone at each level on the
// rows already filtered, as RGBA and with the alpha byte dropped (what an
// RGB file with a transparent colour key would deflate). MB/s are of the
// image's RGBA bytes, so the rows compare with each other.
void png_floor_table(const std::vector<Image>& images, int repeat, double base_ms) {
  const double mb = double(images[0].pixels()) * 4 / 1e6;
  std::printf("\n| stage | level | ms/image | MB/s of RGBA | KiB/image | x memcpy | speed-up |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  std::vector<unsigned char> copy(images[0].pixels() * 4);
  double ms = 0;
  for (const Image& im : images) {
    ms += median_ms(repeat, [&] {
      std::memcpy(copy.data(), im.plane(0).data(), copy.size());
      asm volatile("" : : "r"(copy.data()) : "memory");
    });
  }
  const double memcpy_ms = ms / double(images.size());
  std::printf("| memcpy of the pixels | - | %.3f | %.0f | - | 1.0 | %.1f |\n", memcpy_ms,
              mb / memcpy_ms * 1e3, base_ms / memcpy_ms);
  ms = 0;
  for (const Image& im : images) {
    ms += median_ms(repeat, [&] {
      // Level 0 stores: what remains is the filter and the container.
      const auto png =
          encode_png_rgba8(im.plane(0), im.width(), im.height(), {PngFilter::up, 0, true});
      asm volatile("" : : "r"(png.data()) : "memory");
    });
  }
  ms /= double(images.size());
  std::printf(
      "| our encoder, RGB + key, level 0 (stored): key check, filter, CRC, container | 0 | %.3f | "
      "%.0f | - | %.1f | %.1f |\n",
      ms, mb / ms * 1e3, ms / memcpy_ms, base_ms / ms);
  for (const int channels : {4, 3}) {
    std::vector<std::vector<unsigned char>> rows;
    for (const Image& im : images) rows.push_back(up_rows(im, channels));
    for (int level : {1, 2, 3, 4, 6}) {
      const Result r = deflate_only(rows, level, repeat);
      std::printf("| libdeflate alone, %s rows, Up | %d | %.3f | %.0f | %.0f | %.1f | %.2f |\n",
                  channels == 4 ? "RGBA" : "RGB", level, r.ms, mb / r.ms * 1e3, r.kib,
                  r.ms / memcpy_ms, base_ms / r.ms);
    }
  }
}

void png_table(const std::vector<Image>& images, int repeat) {
  OIIO::ImageSpec spec(images[0].width(), images[0].height(), 4, OIIO::TypeDesc::UINT8);
  spec.attribute("png:compressionLevel", 1);
  spec.attribute("png:filter", 0x20);  // PNG_FILTER_UP
  const Result base = measure(images, repeat, [&](const Image& im) {
    return encode_with_oiio("image.png", spec, OIIO::TypeDesc::UINT8, im.plane(0).data());
  });
  std::printf("| encoder | filter | level | ms/image | KiB/image | speed-up | size ratio |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  std::printf("| libpng (zlib), RGBA | up | 1 | %.2f | %.0f | 1.00 | 1.000 |\n", base.ms, base.kib);
  const std::pair<PngFilter, const char*> filters[] = {
      {PngFilter::none, "none"},   {PngFilter::sub, "sub"},     {PngFilter::up, "up"},
      {PngFilter::average, "avg"}, {PngFilter::paeth, "paeth"}, {PngFilter::adaptive, "adaptive"}};
  // Ours: RGB with the colour key where it holds (the default), and RGBA.
  for (const bool key : {false, true}) {
    for (const auto& [filter, name] : filters) {
      for (int level : {1, 2, 3, 6}) {
        const Result r = measure(images, repeat, [&](const Image& im) {
          return encode_png_rgba8(im.plane(0), im.width(), im.height(), {filter, level, key});
        });
        std::printf("| libdeflate, %s | %s | %d | %.2f | %.0f | %.2f | %.3f |\n",
                    key ? "RGB + key" : "RGBA", name, level, r.ms, r.kib, base.ms / r.ms,
                    r.kib / base.kib);
      }
    }
  }
  // The floor: libdeflate alone on rows already Up-filtered (no filtering,
  // no container), of the whole image and of the covered box only.
  for (const bool box_only : {false, true}) {
    std::vector<std::vector<unsigned char>> rows;
    for (const Image& im : images) rows.push_back(up_filtered(im, box_only));
    const Result r = deflate_only(rows, 2, repeat);
    std::printf("| deflate only, %s | up | 2 | %.2f | %.0f | %.2f | %.3f |\n",
                box_only ? "covered box" : "whole image", r.ms, r.kib, base.ms / r.ms,
                r.kib / base.kib);
  }
  png_floor_table(images, repeat, base.ms);
}

void exr_table(const std::vector<Image>& images, int repeat) {
  // The error half floats make in the normals, over every covered pixel.
  double worst_deg = 0, sum_deg = 0, worst_component = 0;
  std::size_t covered = 0;
  for (const Image& im : images) {
    for (std::size_t i = 0; i < im.pixels(); ++i) {
      if (im.depth()[i] == kBackgroundDepth) continue;
      const Vec3 n = decode_octahedral(
          {std::bit_cast<float>(im.plane(1)[i]), std::bit_cast<float>(im.plane(2)[i])});
      const Vec3 h{float(Imath::half(n.x)), float(Imath::half(n.y)), float(Imath::half(n.z))};
      const double len = std::sqrt(double(h.x) * h.x + double(h.y) * h.y + double(h.z) * h.z);
      const double dot = (double(n.x) * h.x + double(n.y) * h.y + double(n.z) * h.z) / len;
      const double deg = std::acos(std::min(1.0, dot)) * 180.0 / M_PI;
      worst_deg = std::max(worst_deg, deg);
      sum_deg += deg;
      worst_component = std::max({worst_component, std::abs(double(h.x) - n.x),
                                  std::abs(double(h.y) - n.y), std::abs(double(h.z) - n.z)});
      ++covered;
    }
  }
  std::printf(
      "half normals over %zu covered pixels: angle error max %.4f deg, mean %.4f deg; "
      "largest component error %.2e\n\n",
      covered, worst_deg, covered ? sum_deg / double(covered) : 0.0, worst_component);

  int default_threads = 0;
  OIIO::getattribute("exr_threads", default_threads);
  std::printf("| pixels | normals | compression | OpenEXR threads | ms/image | KiB/image |\n");
  std::printf("|---|---|---|---|---|---|\n");
  struct Layout {
    bool window, half;
  };
  for (const Layout layout : {Layout{false, false}, Layout{true, false}, Layout{true, true}}) {
    for (const char* compression : {"none", "rle", "zips", "zip", "piz"}) {
      for (int threads : {1, 0}) {
        // A global of OpenImageIO: set here in the benchmark only, never by the library.
        OIIO::attribute("exr_threads", threads);
        const ExrOptions options{compression, layout.half, layout.window};
        const Result r = measure(
            images, repeat, [&](const Image& im) { return encode_explorable_exr(im, options); });
        std::printf("| %s | %s | %s | %s | %.2f | %.0f |\n",
                    layout.window ? "data window" : "whole frame", layout.half ? "half" : "float",
                    compression, threads == 1 ? "off (1)" : "on (hardware)", r.ms, r.kib);
      }
    }
  }
  OIIO::attribute("exr_threads", default_threads);
}

}  // namespace

int main(int argc, char** argv) {
  std::string db;
  int repeat = 3, every = 1;
  CLI::App app{"PNG / OpenEXR encoder settings compared on a Cinema database's images"};
  bench::add_database_option(app, db);
  app.add_option("--repeat", repeat, "encodes per image and setting (the median is taken)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--every", every, "take every n-th image only")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<fs::path> files = bench::database_images(db);
    const bool png = files[0].extension() == ".png";
    std::vector<Image> images;
    for (std::size_t n = 0; n < files.size(); n += std::size_t(every)) {
      if ((files[n].extension() == ".png") != png) continue;
      images.push_back(image_codecs().read_image(
          files[n], png ? ImageType::static_color : ImageType::explorable));
    }
    std::printf("%zu %s images of %s, %dx%d, median of %d encodes into memory, 1 thread\n\n",
                images.size(), png ? "PNG" : "OpenEXR", db.c_str(), images[0].width(),
                images[0].height(), repeat);
    if (png) {
      png_table(images, repeat);
    } else {
      exr_table(images, repeat);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "codec_choices: %s\n", e.what());
    return 1;
  }
  return 0;
}
