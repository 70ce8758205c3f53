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
/// Every file is read through OpenImageIO. PNG is written without it: a rank
/// that writes only static images never loads the codec module
/// (tasks/image_codecs.hpp), nor OpenImageIO's dependencies and their threads.
#include <filesystem>
#include <span>
#include <string_view>

#include "render/image.hpp"

namespace cinesched {

/// "png" or "exr".
std::string_view image_file_extension(ImageType type);

/// Writes atomically (runtime/atomic_file.hpp, unsynced: the database's seal
/// or step syncs it), so a failure never leaves a truncated file under
/// `path`. Throws std::runtime_error.
void write_image_file(const Image& image, const std::filesystem::path& path);

/// Writes an encoded image file the same way: all of `encoded` or nothing,
/// under a temporary name renamed once complete. Throws std::runtime_error
/// naming `path` and the system's reason (a full disk, a file size limit).
void write_encoded_image(const std::filesystem::path& path, std::span<const unsigned char> encoded);

/// Reads a file written by write_image_file (tests and tools): the whole
/// display window, background (depth +inf) outside an OpenEXR data window.
Image read_image_file(const std::filesystem::path& path, ImageType type);

}  // namespace cinesched
