#pragma once
/// @brief Writes sub-images before compositing (OpenEXR via OpenImageIO) with a JSON index.
///
/// For `cinesched render --dump-subimages DIR`: each rank writes its own
/// files, so no communication is needed, and other compositors can read the
/// same inputs. Files are DIR/rank0003_image0012.exr with float channels
/// R,G,B,A (colour / 255) and Z for static images, or Z, scalar, normal_u,
/// normal_v for explorable ones (Z = depth, +inf for background), and
/// DIR/rank0003.json listing them:
///   {"rank": 3, "images": [{"image": 12, "file": "rank0003_image0012.exr",
///    "type": "static", "width": 64, "height": 48, "active_pixels": 1234}]}
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

#include "render/image.hpp"

namespace cinesched {

/// Writes one sub-image file; returns its index entry. The rank's index is
/// written separately (write_subimage_index), once all its entries are known.
nlohmann::json write_subimage(const std::filesystem::path& dir, int rank, const Image& image,
                              int id);
void write_subimage_index(const std::filesystem::path& dir, int rank,
                          const nlohmann::json& entries);

/// Writes images[j] as image number ids[j] of `rank` into `dir` (created if
/// missing) plus the rank's index; returns the image files written. Throws
/// std::runtime_error naming the file when a write fails.
std::vector<std::filesystem::path> dump_subimages(const std::filesystem::path& dir, int rank,
                                                  std::span<const Image* const> images,
                                                  std::span<const int> ids);

/// Reads a file written by dump_subimages back, bit for bit.
Image read_subimage(const std::filesystem::path& file);

}  // namespace cinesched
