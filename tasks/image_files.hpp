#pragma once
/// @brief Image files: PNG for static, OpenEXR for explorable.
///
/// Static images are written as 8-bit RGBA PNG (our encoder on libdeflate,
/// tasks/png_encoder.hpp). Explorable images are written as multi-channel
/// OpenEXR through OpenImageIO with channels Z (depth, float), scalar
/// (float) and N.X N.Y N.Z (the unit normal decoded from the octahedral
/// planes, half float), names that EXR viewers understand. Its data window
/// is the rectangle of covered pixels and its display window the image;
/// outside the data window every pixel is background (tasks/exr_encoder.hpp).
/// Every file is read through OpenImageIO.
#include <filesystem>
#include <string_view>

#include "render/image.hpp"

namespace cinesched {

/// "png" or "exr".
std::string_view image_file_extension(ImageType type);

/// Writes atomically (runtime/atomic_file.hpp, unsynced: the database's seal
/// or step syncs it), so a failure never leaves a truncated file under
/// `path`. Throws std::runtime_error.
void write_image_file(const Image& image, const std::filesystem::path& path);

/// Reads a file written by write_image_file (tests and tools): the whole
/// display window, background (depth +inf) outside an OpenEXR data window.
Image read_image_file(const std::filesystem::path& path, ImageType type);

}  // namespace cinesched
