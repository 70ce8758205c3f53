#pragma once
/// @brief PNG encoding of RGBA8 pixels on libdeflate, in memory.
///
/// libpng compresses only through zlib, whose fastest level costs 15-23 ms
/// for a 1024x1024 image of ours; libdeflate's is several times faster for
/// files of about the same size (docs/PERFORMANCE.md, "Encoders"). So the
/// PNG container is written here: signature, IHDR (8-bit RGBA, or RGB with
/// a tRNS colour key, no interlace), the filtered rows deflated into IDAT chunks in zlib format,
/// IEND, each chunk with its CRC-32. Decoders read it as any other PNG
/// (tests: libpng through OpenImageIO, pixel for pixel; pngcheck).
#include <cstdint>
#include <span>
#include <vector>

namespace cinesched {

/// The PNG row filter (PNG spec 9.2) applied to every row, or `adaptive`:
/// per row the one whose bytes have the smallest sum of absolute values as
/// signed bytes (libpng's heuristic).
enum class PngFilter { none = 0, sub = 1, up = 2, average = 3, paeth = 4, adaptive = 5 };

struct PngOptions {
  PngFilter filter = PngFilter::up;
  int level = 2;  ///< libdeflate's compression level, 0 (stored) to 12
  /// When every pixel is either 0 (transparent black: the background) or
  /// opaque and not black, as a render leaves them, write RGB with a tRNS
  /// colour key of black instead of RGBA: decoders expand it to the same
  /// RGBA pixels (PNG spec 11.3.2.1), and deflate has 3 bytes a pixel
  /// instead of 4. Any other image is written as RGBA.
  bool colour_key = true;
};

/// The PNG file of a `width` x `height` image, `rgba` row after row, one
/// word per pixel with R in the low byte (render/image.hpp). Throws
/// std::invalid_argument if the sizes do not match or an option is out of range.
std::vector<unsigned char> encode_png_rgba8(std::span<const std::uint32_t> rgba, int width,
                                            int height, PngOptions options = {});

}  // namespace cinesched
