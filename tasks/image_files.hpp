#pragma once
/// @brief Image files through OpenImageIO: PNG for static, OpenEXR for explorable.
///
/// Static images are written as 8-bit RGBA PNG. Explorable images are
/// written as float32 multi-channel OpenEXR with channels Z (depth; +inf on
/// background), scalar, and N.X N.Y N.Z (the unit normal decoded from the
/// octahedral planes; 0 on background), names that EXR viewers understand.
#include <filesystem>
#include <string_view>

#include "render/image.hpp"

namespace cinesched {

/// "png" or "exr".
std::string_view image_file_extension(ImageType type);

/// Writes atomically: to a temporary name, then renamed, so a failure never
/// leaves a truncated file under `path`. Throws std::runtime_error.
void write_image_file(const Image& image, const std::filesystem::path& path);

/// Reads a file written by write_image_file (tests and tools).
Image read_image_file(const std::filesystem::path& path, ImageType type);

}  // namespace cinesched
