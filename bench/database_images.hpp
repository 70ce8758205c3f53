#pragma once
// The image files of a Cinema database directory, sorted by name, and the
// --db flag of the benches that read them.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace cinesched::bench {

/// Its .png and .exr files, not the dotted names of a write in progress
/// (`.name.png.tmp`, runtime/atomic_file.hpp, or an older `.name.partial.png`).
/// Throws std::runtime_error if there are none: a bench has nothing to time.
inline std::vector<std::filesystem::path> database_images(const std::filesystem::path& db) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(db)) {
    const std::string ext = entry.path().extension().string();
    if (entry.is_regular_file() && (ext == ".png" || ext == ".exr") &&
        entry.path().filename().string()[0] != '.') {
      files.push_back(entry.path());
    }
  }
  if (files.empty()) throw std::runtime_error("no .png or .exr files in '" + db.string() + "'");
  std::sort(files.begin(), files.end());
  return files;
}

/// Registers --db DIR, required: the database whose images a bench reads.
inline void add_database_option(CLI::App& app, std::string& db) {
  app.add_option("--db", db, "Cinema database directory (its .png or .exr files)")->required();
}

}  // namespace cinesched::bench
