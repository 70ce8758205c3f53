#include "tasks/image_files.hpp"

#include "tasks/image_codecs.hpp"

namespace cinesched {

std::string_view image_file_extension(ImageType type) {
  return type == ImageType::static_color ? "png" : "exr";
}

void write_image_file(const Image& image, const std::filesystem::path& path) {
  image_codecs().write_image(image, path);
}

Image read_image_file(const std::filesystem::path& path, ImageType type) {
  return image_codecs().read_image(path, type);
}

}  // namespace cinesched
