#include "tasks/image_files.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/atomic_file.hpp"
#include "tasks/image_codecs.hpp"
#include "tasks/png_encoder.hpp"

namespace cinesched {

std::string_view image_file_extension(ImageType type) {
  return type == ImageType::static_color ? "png" : "exr";
}

// Every write checked and atomic (runtime/atomic_file.hpp): a full disk is an
// error, never a truncated image that looks written. Synced by the
// database's seal, or by the time_steps step that publishes it.
void write_encoded_image(const std::filesystem::path& path,
                         std::span<const unsigned char> encoded) {
  write_file_atomically(
      path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()),
      {.sync = Sync::later});
}

void write_image_file(const Image& image, const std::filesystem::path& path) {
  std::vector<unsigned char> encoded;
  try {
    // PNG is ours on libdeflate: a rank that writes only PNG never loads the
    // codec module (tasks/image_codecs.hpp).
    encoded = image.type() == ImageType::static_color
                  ? encode_png_rgba8(image.plane(0), image.width(), image.height())
                  : image_codecs().encode_explorable(image);
  } catch (const std::exception& e) {
    throw std::runtime_error("cannot write image '" + path.string() + "': " + e.what());
  }
  write_encoded_image(path, encoded);
}

Image read_image_file(const std::filesystem::path& path, ImageType type) {
  return image_codecs().read_image(path, type);
}

}  // namespace cinesched
