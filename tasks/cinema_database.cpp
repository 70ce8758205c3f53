#include "tasks/cinema_database.hpp"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "runtime/atomic_file.hpp"
#include "tasks/image_files.hpp"

namespace cinesched {

std::string image_file_name(int image, ImageType type) {
  return fmt::format("image_{:04d}.{}", image, image_file_extension(type));
}

void write_cinema_csv(const std::filesystem::path& dir, const std::vector<View>& views,
                      ImageType type) {
  std::string text = "image,phi,theta,FILE\n";
  for (std::size_t i = 0; i < views.size(); ++i) {
    // {:.6f} always prints a decimal point, which keeps phi/theta float columns.
    text += fmt::format("{},{:.6f},{:.6f},{}\n", i, views[i].phi, views[i].theta,
                        image_file_name(int(i), type));
  }
  // In a staging directory, whose seal syncs it.
  write_file_atomically(dir / "data.csv", text, {.sync = Sync::later});
}

namespace {

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace

CinemaTable read_cinema_csv(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  if (!in) throw std::runtime_error("cannot open '" + csv.string() + "'");
  CinemaTable table;
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(csv.string() + ": empty");
  table.columns = split_csv_line(line);
  std::size_t first_file = table.columns.size();
  for (std::size_t c = 0; c < table.columns.size(); ++c) {
    if (table.columns[c] == "FILE" || table.columns[c].starts_with("FILE_")) {
      first_file = std::min(first_file, c);
    } else if (first_file < c) {
      throw std::runtime_error(csv.string() + ": column '" + table.columns[c] +
                               "' follows a FILE column; FILE columns must be last");
    }
  }
  if (first_file == table.columns.size())
    throw std::runtime_error(csv.string() + ": no FILE column");
  for (int row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    auto cells = split_csv_line(line);
    if (cells.size() != table.columns.size()) {
      throw std::runtime_error(fmt::format("{}:{}: {} cells, header has {}", csv.string(), row,
                                           cells.size(), table.columns.size()));
    }
    for (std::size_t c = first_file; c < cells.size(); ++c) {
      if (!std::filesystem::exists(csv.parent_path() / cells[c])) {
        throw std::runtime_error(
            fmt::format("{}:{}: file '{}' does not exist", csv.string(), row, cells[c]));
      }
    }
    table.rows.push_back(std::move(cells));
  }
  return table;
}

}  // namespace cinesched
