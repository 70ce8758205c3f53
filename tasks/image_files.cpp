#include "tasks/image_files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "tasks/image_codecs.hpp"
#include "tasks/png_encoder.hpp"

namespace cinesched {
namespace {

// Writes all of `bytes` to `fd`; false with errno set if the system refused
// any of them (a full disk: ENOSPC; a file size limit: EFBIG).
bool write_all(int fd, const unsigned char* bytes, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, bytes, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    bytes += n;
    size -= std::size_t(n);
  }
  return true;
}

}  // namespace

std::string_view image_file_extension(ImageType type) {
  return type == ImageType::static_color ? "png" : "exr";
}

// Every error checked: OpenImageIO's own file output does not report a short
// write, so a full disk left truncated images behind that looked written
// (PNG, 2026-12-12).
void write_encoded_image(const std::filesystem::path& path,
                         std::span<const unsigned char> encoded) {
  auto tmp = path;
  tmp.replace_filename("." + path.stem().string() + ".partial" + path.extension().string());
  int error = 0;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = errno;
  } else {
    if (!write_all(fd, encoded.data(), encoded.size())) error = errno;
    if (::close(fd) != 0 && error == 0) error = errno;
  }
  if (error != 0) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error("cannot write image '" + path.string() + "': " + std::strerror(error));
  }
  std::filesystem::rename(tmp, path);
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
