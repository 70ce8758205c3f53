#pragma once
/// @brief The image codecs (OpenImageIO), loaded on a rank's first OpenEXR
/// file or first read of an image file.
///
/// OpenImageIO brings about 250 shared libraries and over 100 MiB resident
/// with it (bench/footprint.cpp). Linked into every host, every rank would
/// pay that at start-up, also the many that never write a file (every rank
/// but the root under the gathering policies; every rank of a host that
/// only takes images in memory) or write only PNG, which is ours on
/// libdeflate (tasks/png_encoder.hpp) and needs none of it. So every use of
/// it lives in the module libcinesched_codecs.so, which the first OpenEXR
/// write or image read on a rank loads (dlopen) from the path in the environment variable
/// CINESCHED_CODECS if set, else from beside the file that holds this code (libcinesched.so in
/// prefix/lib or build/lib), or for a program that links the library
/// statically, from its ../lib (prefix/bin -> prefix/lib, build/tools ->
/// build/lib). No path of the build is compiled in: a prefix can move.
#include <filesystem>
#include <vector>

#include "render/image.hpp"

namespace cinesched {

/// Encoders return the file's bytes (tasks/image_files.hpp writes them);
/// all throw std::runtime_error.
struct ImageCodecs {
  /// An explorable image's OpenEXR file (tasks/exr_encoder.hpp).
  std::vector<unsigned char> (*encode_explorable)(const Image& image);
  /// A PNG (static) or OpenEXR (explorable) file, whole display window.
  Image (*read_image)(const std::filesystem::path& path, ImageType type);
  /// A sub-image as float OpenEXR, bit for bit (tasks/subimage_dump.hpp).
  std::vector<unsigned char> (*encode_subimage_exr)(const Image& image);
  Image (*read_subimage_exr)(const std::filesystem::path& file);
};

/// The codecs, the module loaded on first use (thread-safe). Throws
/// std::runtime_error naming every place it looked when it cannot load.
const ImageCodecs& image_codecs();

}  // namespace cinesched
