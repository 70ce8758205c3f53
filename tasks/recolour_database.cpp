#include "tasks/recolour_database.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "render/recolour.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_viewer.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_files.hpp"

namespace cinesched {

namespace fs = std::filesystem;

namespace {

std::size_t column(const CinemaTable& table, const std::string& name, const fs::path& csv) {
  const auto it = std::find(table.columns.begin(), table.columns.end(), name);
  if (it == table.columns.end())
    throw std::invalid_argument(csv.string() + ": no '" + name + "' column");
  return std::size_t(it - table.columns.begin());
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out.flush()) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace

RecolourReport recolour_database(const fs::path& db, const fs::path& out,
                                 const RecolourOptions& options) {
  const fs::path csv = db / "data.csv";
  CinemaTable table;
  try {
    table = read_cinema_csv(csv);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("the database: ") + e.what());
  }
  const std::size_t phi = column(table, "phi", csv), theta = column(table, "theta", csv);
  const std::size_t file = std::size_t(
      std::find_if(table.columns.begin(), table.columns.end(),
                   [](const std::string& c) { return c == "FILE" || c.starts_with("FILE_"); }) -
      table.columns.begin());
  for (const auto& row : table.rows) {
    if (fs::path(row[file]).extension() != ".exr") {
      throw std::invalid_argument(csv.string() + ": '" + row[file] +
                                  "' is not an explorable (OpenEXR) image; only explorable "
                                  "databases (--type explorable) can be recoloured");
    }
  }
  if (path_within(out, db)) {
    throw std::invalid_argument("'" + out.string() + "' is the database '" + db.string() +
                                "' or inside it; choose a directory outside it");
  }
  OutputLock lock(out);
  if (std::string why = database_replace_problem(out); !why.empty())
    throw std::invalid_argument("'" + out.string() + "': " + why);

  RecolourReport report;
  report.images = int(table.rows.size());
  if (options.range) {
    report.range = *options.range;
  } else {
    // The one range of every image, as a job's auto range is.
    std::optional<std::array<float, 2>> all;
    for (const auto& row : table.rows) {
      const auto r = scalar_range(read_image_file(db / row[file], ImageType::explorable));
      if (!r) continue;
      all = all ? std::array<float, 2>{std::min((*all)[0], (*r)[0]), std::max((*all)[1], (*r)[1])}
                : *r;
    }
    report.range = all ? *all : std::array<float, 2>{0, 1};
    if (!(report.range[0] < report.range[1]))
      report.range = {report.range[0] - 0.5f, report.range[0] + 0.5f};
  }
  const ScalarColouring colouring{
      .enabled = !options.flat, .lo = report.range[0], .hi = report.range[1], .map = options.map};

  StagedDatabase staged(out);
  std::string text;
  for (std::size_t c = 0; c < table.columns.size(); ++c) text += (c ? "," : "") + table.columns[c];
  text += "\n";
  for (const auto& row : table.rows) {
    const Image explorable = read_image_file(db / row[file], ImageType::explorable);
    const std::string png = fs::path(row[file]).replace_extension(".png").string();
    if (fs::path(png).has_parent_path())
      fs::create_directories(staged.dir() / fs::path(png).parent_path());
    write_image_file(
        recolour(explorable, colouring, view_direction(std::stof(row[phi]), std::stof(row[theta]))),
        staged.dir() / png);
    for (std::size_t c = 0; c < row.size(); ++c)
      text += (c ? "," : "") + (c == file ? png : row[c]);
    text += "\n";
  }
  write_text(staged.dir() / "data.csv", text);
  nlohmann::ordered_json record = {
      {"recoloured_from", fs::absolute(db).lexically_normal().string()},
      {"colour_map", options.flat ? std::string("flat") : std::string(to_string(options.map))},
      {"scalar_range", report.range},
      {"scalar_range_from", options.range ? "given" : "the images"},
      {"shading", "headlight along each view's axis"}};
  write_text(staged.dir() / "recolour.json", record.dump(2) + "\n");
  write_cinema_viewer(staged.dir());
  staged.seal();
  return report;
}

}  // namespace cinesched
