#include "tasks/png_encoder.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

namespace cinesched {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the RGBA words are read as their byte sequence");

constexpr std::size_t kMaxChunk = 0x7fffffff;  // PNG chunk lengths are 31-bit

// One compressor per thread and level, kept: allocating one costs more than
// compressing a small image, and write tasks run on the executor's threads.
class Compressor {
 public:
  ~Compressor() { libdeflate_free_compressor(c_); }
  libdeflate_compressor* get(int level) {
    if (c_ == nullptr || level != level_) {
      libdeflate_free_compressor(c_);
      c_ = libdeflate_alloc_compressor(level);
      level_ = level;
      if (c_ == nullptr) throw std::bad_alloc();
    }
    return c_;
  }

 private:
  libdeflate_compressor* c_ = nullptr;
  int level_ = -1;
};

// Filters one row of n bytes; `up` is the raw row above (zeros for the first
// row). The encoder's filters read only raw bytes, so every byte is
// independent and the loops vectorise.
void filter_row(PngFilter f, const unsigned char* cur, const unsigned char* up, unsigned char* out,
                std::size_t n, std::size_t b) {
  switch (f) {
    case PngFilter::none:
      std::memcpy(out, cur, n);
      return;
    case PngFilter::sub:
      std::memcpy(out, cur, b);
#pragma omp simd
      for (std::size_t i = b; i < n; ++i) out[i] = (unsigned char)(cur[i] - cur[i - b]);
      return;
    case PngFilter::up:
#pragma omp simd
      for (std::size_t i = 0; i < n; ++i) out[i] = (unsigned char)(cur[i] - up[i]);
      return;
    case PngFilter::average:
      for (std::size_t i = 0; i < b; ++i) out[i] = (unsigned char)(cur[i] - (up[i] >> 1));
#pragma omp simd
      for (std::size_t i = b; i < n; ++i)
        out[i] = (unsigned char)(cur[i] - ((unsigned(cur[i - b]) + up[i]) >> 1));
      return;
    case PngFilter::paeth:
      // With a = c = 0 the predictor is b (the byte above).
      for (std::size_t i = 0; i < b; ++i) out[i] = (unsigned char)(cur[i] - up[i]);
#pragma omp simd
      for (std::size_t i = b; i < n; ++i) {
        const int a = cur[i - b], u = up[i], c = up[i - b];
        const int pa = std::abs(u - c), pb = std::abs(a - c), pc = std::abs(a + u - 2 * c);
        const int pred = (pa <= pb && pa <= pc) ? a : (pb <= pc ? u : c);
        out[i] = (unsigned char)(cur[i] - pred);
      }
      return;
    case PngFilter::adaptive:
      break;
  }
  throw std::logic_error("filter_row: adaptive is not a filter of its own");
}

// Whether every pixel is 0 or opaque and not black: then RGB with black as
// the transparent colour key decodes to the same RGBA words.
bool colour_key_fits(std::span<const std::uint32_t> rgba) {
  unsigned misfits = 0;
#pragma omp simd reduction(| : misfits)
  for (std::size_t i = 0; i < rgba.size(); ++i) {
    const std::uint32_t p = rgba[i];
    misfits |= unsigned(p != 0) & (unsigned((p >> 24) != 0xFFu) | unsigned((p & 0xFFFFFFu) == 0));
  }
  return misfits == 0;
}

// One row of RGBA words as RGB bytes; `out` has room for one byte more
// than 3 per pixel (each word is stored whole, its alpha overwritten next).
void rgb_row(const std::uint32_t* px, std::size_t n, unsigned char* out) {
  for (std::size_t x = 0; x < n; ++x) std::memcpy(out + 3 * x, px + x, 4);
}

// libpng's heuristic: the sum of the bytes as signed values' magnitudes.
std::size_t row_cost(const unsigned char* row, std::size_t n) {
  std::size_t sum = 0;
#pragma omp simd reduction(+ : sum)
  for (std::size_t i = 0; i < n; ++i) sum += std::size_t(row[i] < 128 ? row[i] : 256 - row[i]);
  return sum;
}

void store_u32(unsigned char* at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) at[k] = (unsigned char)(v >> (24 - 8 * k));
}

// Appends a chunk: length, type, data, and the CRC-32 of type and data.
void put_chunk(std::vector<unsigned char>& out, const char (&type)[5], const unsigned char* data,
               std::size_t size) {
  const std::size_t start = out.size();
  out.resize(start + 12 + size);
  unsigned char* chunk = out.data() + start;
  store_u32(chunk, std::uint32_t(size));
  for (int k = 0; k < 4; ++k) chunk[4 + k] = (unsigned char)type[k];
  if (size > 0) std::memcpy(chunk + 8, data, size);
  store_u32(chunk + 8 + size, libdeflate_crc32(0, chunk + 4, size + 4));
}

}  // namespace

std::vector<unsigned char> encode_png_rgba8(std::span<const std::uint32_t> rgba, int width,
                                            int height, PngOptions options) {
  if (width <= 0 || height <= 0 || rgba.size() != std::size_t(width) * std::size_t(height)) {
    throw std::invalid_argument("encode_png_rgba8: " + std::to_string(rgba.size()) +
                                " pixels for a " + std::to_string(width) + "x" +
                                std::to_string(height) + " image");
  }
  if (options.level < 0 || options.level > 12) {
    throw std::invalid_argument("encode_png_rgba8: level " + std::to_string(options.level) +
                                ": allowed are 0 to 12");
  }
  const int filter = int(options.filter);
  if (filter < 0 || filter > int(PngFilter::adaptive)) {
    throw std::invalid_argument("encode_png_rgba8: filter " + std::to_string(filter) +
                                ": allowed are none, sub, up, average, paeth, adaptive");
  }
  const bool keyed = options.colour_key && colour_key_fits(rgba);
  const std::size_t bpp = keyed ? 3 : 4;
  const std::size_t row = std::size_t(width) * bpp;
  const auto* pixels = reinterpret_cast<const unsigned char*>(rgba.data());
  // The filtered rows in a buffer the thread keeps: a fresh one costs a page
  // fault per 4 KiB each time (3 ms for 1024x1024, more than filtering).
  static thread_local std::vector<unsigned char> scratch;
  const std::size_t filtered_size = (row + 1) * std::size_t(height);
  if (scratch.size() < filtered_size) scratch.resize(filtered_size);
  unsigned char* const filtered = scratch.data();
  // RGB rows: this one and the one above, as filters read them.
  std::vector<unsigned char> rgb;
  if (keyed) rgb.assign(2 * (row + 1), 0);
  const std::vector<unsigned char> zeros(row, 0);
  std::vector<unsigned char> trial;
  if (options.filter == PngFilter::adaptive) trial.resize(row);
  for (int y = 0; y < height; ++y) {
    const unsigned char* cur = pixels + std::size_t(y) * width * 4;
    const unsigned char* up = y > 0 ? cur - std::size_t(width) * 4 : zeros.data();
    if (keyed) {
      unsigned char* here = rgb.data() + (y % 2) * (row + 1);
      rgb_row(rgba.data() + std::size_t(y) * width, std::size_t(width), here);
      up = y > 0 ? rgb.data() + ((y + 1) % 2) * (row + 1) : zeros.data();
      cur = here;
    }
    unsigned char* out = filtered + std::size_t(y) * (row + 1);
    PngFilter f = options.filter;
    if (f == PngFilter::adaptive) {
      std::size_t best = SIZE_MAX;
      for (PngFilter candidate :
           {PngFilter::none, PngFilter::sub, PngFilter::up, PngFilter::average, PngFilter::paeth}) {
        filter_row(candidate, cur, up, trial.data(), row, bpp);
        const std::size_t cost = row_cost(trial.data(), row);
        if (cost < best) {
          best = cost;
          f = candidate;
          std::memcpy(out + 1, trial.data(), row);
        }
      }
    } else {
      filter_row(f, cur, up, out + 1, row, bpp);
    }
    out[0] = (unsigned char)f;
  }

  static thread_local Compressor compressor;
  libdeflate_compressor* c = compressor.get(options.level);
  // Not value-initialised: of its pages only those deflate writes are touched.
  const std::size_t bound = libdeflate_zlib_compress_bound(c, filtered_size);
  const std::unique_ptr<unsigned char[]> idat(new unsigned char[bound]);
  const std::size_t deflated =
      libdeflate_zlib_compress(c, filtered, filtered_size, idat.get(), bound);
  if (deflated == 0) throw std::logic_error("libdeflate: output larger than its own bound");

  std::vector<unsigned char> png;
  png.reserve(deflated + 64 + 12 * (deflated / kMaxChunk));
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  png.resize(sizeof kSignature);
  std::memcpy(png.data(), kSignature, sizeof kSignature);
  std::array<unsigned char, 13> ihdr{};
  store_u32(ihdr.data(), std::uint32_t(width));
  store_u32(ihdr.data() + 4, std::uint32_t(height));
  ihdr[8] = 8;              // bits per sample
  ihdr[9] = keyed ? 2 : 6;  // colour type: RGB or RGBA
  // compression 0 (deflate), filter method 0, interlace 0 (none)
  put_chunk(png, "IHDR", ihdr.data(), ihdr.size());
  if (keyed) {
    // The transparent colour: black, three 16-bit samples.
    static constexpr unsigned char kBlack[6] = {};
    put_chunk(png, "tRNS", kBlack, sizeof kBlack);
  }
  for (std::size_t at = 0; at < deflated; at += kMaxChunk)
    put_chunk(png, "IDAT", idat.get() + at, std::min(kMaxChunk, deflated - at));
  put_chunk(png, "IEND", nullptr, 0);
  return png;
}

}  // namespace cinesched
