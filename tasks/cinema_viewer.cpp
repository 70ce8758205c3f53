#include "tasks/cinema_viewer.hpp"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string_view>

#include "runtime/atomic_file.hpp"

namespace cinesched {

namespace viewer_files {
extern const std::string_view kIndexHtml;
extern const std::string_view kViewerJs;
}  // namespace viewer_files

namespace {

namespace fs = std::filesystem;

// For browsing only: synced with the staging directory it is sealed in, or
// not at all in a time_steps database, whose next step writes it again.
void replace_file(const fs::path& path, std::string_view text) {
  write_file_atomically(path, text, {.sync = Sync::later});
}

}  // namespace

std::vector<std::string> cinema_viewer_files() {
  return {"index.html", "cinema_viewer.js", "data.csv.js"};
}

void write_cinema_viewer(const fs::path& dir) {
  std::ifstream in(dir / "data.csv", std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + (dir / "data.csv").string());
  const std::string csv{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  replace_file(dir / "index.html", viewer_files::kIndexHtml);
  replace_file(dir / "cinema_viewer.js", viewer_files::kViewerJs);
  std::string js = "window.cinemaDataCsv = \"\";\n";
  for (std::size_t at = 0; at < csv.size();) {
    const std::size_t end = std::min(csv.find('\n', at), csv.size());
    js += data_csv_js_line(std::string_view(csv).substr(at, end - at));
    at = end + 1;
  }
  replace_file(dir / "data.csv.js", js);
}

std::string data_csv_js_line(std::string_view line) {
  // A JSON string is a JavaScript string literal.
  return "window.cinemaDataCsv += " + nlohmann::json(std::string(line) + "\n").dump() + ";\n";
}

}  // namespace cinesched
