#pragma once
/// @brief The image codecs (OpenImageIO), loaded on a rank's first image file.
///
/// OpenImageIO brings about 250 shared libraries and over 100 MiB resident
/// with it (bench/footprint.cpp). Linked into every host, every rank would
/// pay that at start-up, also the many that never write a file (every rank
/// but the root under the gathering policies; every rank of a host that
/// only takes images in memory). So every use of it lives in the module
/// libcinesched_codecs.so, which the first image read or write on a rank
/// loads (dlopen) from the path in the environment variable CINESCHED_CODECS
/// if set, else from beside the file that holds this code (libcinesched.so in
/// prefix/lib or build/lib), or for a program that links the library
/// statically, from its ../lib (prefix/bin -> prefix/lib, build/tools ->
/// build/lib). No path of the build is compiled in: a prefix can move.
#include <filesystem>

#include "render/image.hpp"

namespace cinesched {

struct ImageCodecs {
  /// PNG (static) or OpenEXR (explorable), atomically (temporary, rename).
  void (*write_image)(const Image& image, const std::filesystem::path& path);
  Image (*read_image)(const std::filesystem::path& path, ImageType type);
  /// A sub-image as float OpenEXR, bit for bit (tasks/subimage_dump.hpp).
  void (*write_subimage_exr)(const std::filesystem::path& file, const Image& image);
  Image (*read_subimage_exr)(const std::filesystem::path& file);
};

/// The codecs, the module loaded on first use (thread-safe). Throws
/// std::runtime_error naming every place it looked when it cannot load.
const ImageCodecs& image_codecs();

}  // namespace cinesched
