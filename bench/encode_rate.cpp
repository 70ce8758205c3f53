// The image encoder's own rate on a database's images: each PNG (static) or
// OpenEXR (explorable) file is read back into an Image, then written again
// with write_image_file, as a run writes them (the same settings:
// tasks/image_files.cpp) into a fresh directory on a tmpfs, so that what is
// timed is encoding, not the disk: the bound bench/throughput.sh compares
// the measured write rate of `cinesched render` with.
//
//   encode_rate --db out/throughput/.../no-gather.cdb [--tmp /dev/shm] [--repeat 3] [--json]
//
// Per image the median of --repeat writes; MB/s = encoded bytes / seconds.
// Removes only the directory it made and the files it wrote there.
#include <linux/magic.h>
#include <sys/vfs.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench/database_images.hpp"
#include "bench/median.hpp"
#include "tasks/image_codecs.hpp"
#include "tasks/image_files.hpp"

namespace {

namespace fs = std::filesystem;
using namespace cinesched;

// The directory made for the writes, removed with what was written in it.
class ScratchDirectory {
 public:
  explicit ScratchDirectory(const fs::path& parent) {
    std::string name = (parent / "cinesched-encode-XXXXXX").string();
    if (::mkdtemp(name.data()) == nullptr)
      throw std::runtime_error("cannot make a directory in '" + parent.string() + "'");
    path_ = name;
  }
  ~ScratchDirectory() {
    std::error_code ignored;
    for (const fs::path& f : written_) fs::remove(f, ignored);
    fs::remove(path_, ignored);  // only if empty: nothing of anyone else's goes
  }
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;

  fs::path file(const std::string& name) {
    written_.push_back(path_ / name);
    return written_.back();
  }

 private:
  fs::path path_;
  std::vector<fs::path> written_;
};

}  // namespace

int main(int argc, char** argv) {
  std::string db, tmp = "/dev/shm";
  int repeat = 3;
  bool json = false;
  CLI::App app{"PNG / OpenEXR encoding rate of a Cinema database's images, into a tmpfs"};
  bench::add_database_option(app, db);
  app.add_option("--tmp", tmp, "where to write (a tmpfs, so the disk is not timed)")
      ->capture_default_str();
  app.add_option("--repeat", repeat, "writes per image (the median is taken)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_flag("--json", json, "one JSON object instead of the text line");
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<fs::path> files = bench::database_images(db);
    struct statfs fs_info {};
    const bool tmpfs = ::statfs(tmp.c_str(), &fs_info) == 0 && fs_info.f_type == TMPFS_MAGIC;
    if (!tmpfs) {
      std::fprintf(stderr, "encode_rate: warning: '%s' is not a tmpfs, the disk is timed too\n",
                   tmp.c_str());
    }
    // Loaded before any timing: it reads the files, and encodes explorable ones.
    const ImageCodecs& codecs = image_codecs();
    ScratchDirectory scratch(tmp);
    double seconds = 0, file_bytes = 0, encoded_bytes = 0, pixels = 0;
    for (std::size_t n = 0; n < files.size(); ++n) {
      const fs::path& in = files[n];
      const ImageType type =
          in.extension() == ".png" ? ImageType::static_color : ImageType::explorable;
      const Image image = codecs.read_image(in, type);
      const fs::path out = scratch.file("image" + std::to_string(n) + in.extension().string());
      seconds += 1e-3 * bench::median_ms(repeat, [&] { write_image_file(image, out); });
      file_bytes += double(fs::file_size(in));
      encoded_bytes += double(fs::file_size(out));
      pixels += double(image.pixels());
    }
    const double images = double(files.size());
    if (json) {
      std::printf(
          "{\"images\": %zu, \"repeat\": %d, \"tmpfs\": %s, \"seconds_per_image\": %.9f, "
          "\"encoded_bytes_per_image\": %.1f, \"file_bytes_per_image\": %.1f, "
          "\"megabytes_per_second\": %.3f, \"megapixels_per_second\": %.3f}\n",
          files.size(), repeat, tmpfs ? "true" : "false", seconds / images, encoded_bytes / images,
          file_bytes / images, encoded_bytes / seconds / 1e6, pixels / seconds / 1e6);
    } else {
      std::printf(
          "%zu images of %s: encoding into %s%s %.3f ms/image, %.1f MB/s of file "
          "(%.1f KiB per image; the database's files: %.1f KiB), %.1f Mpixel/s, "
          "median of %d writes per image, 1 thread\n",
          files.size(), db.c_str(), tmp.c_str(), tmpfs ? "" : " (not a tmpfs)",
          1e3 * seconds / images, encoded_bytes / seconds / 1e6, encoded_bytes / images / 1024,
          file_bytes / images / 1024, pixels / seconds / 1e6, repeat);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "encode_rate: %s\n", e.what());
    return 1;
  }
  return 0;
}
