#pragma once
// The image files of a Cinema database directory, sorted by name.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace cinesched::bench {

/// Its .png and .exr files, not the dotted names of a write in progress
/// (`.name.png.tmp`, runtime/atomic_file.hpp, or an older `.name.partial.png`).
inline std::vector<std::filesystem::path> database_images(const std::filesystem::path& db) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(db)) {
    const std::string ext = entry.path().extension().string();
    if (entry.is_regular_file() && (ext == ".png" || ext == ".exr") &&
        entry.path().filename().string()[0] != '.') {
      files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace cinesched::bench
