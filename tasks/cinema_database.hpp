#pragma once
/// @brief Cinema Spec D database: `data.csv` beside the image files.
///
/// Header: parameter columns `image,phi,theta` then `FILE` last; floats are
/// always written with a decimal point (Spec D readers type columns from
/// their text); FILE paths are relative to the database directory.
#include <filesystem>
#include <string>
#include <vector>

#include "render/camera.hpp"
#include "render/image.hpp"

namespace cinesched {

/// File name of image i inside the database ("image_0007.png").
std::string image_file_name(int image, ImageType type);

/// Writes `dir/data.csv` for `views` atomically (runtime/atomic_file.hpp),
/// unsynced: `dir` is a staging directory, whose seal syncs it.
void write_cinema_csv(const std::filesystem::path& dir, const std::vector<View>& views,
                      ImageType type);

/// One parsed row of a Spec D csv: the header's column names and the row's cells.
struct CinemaTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
};

/// Reads and checks a Spec D csv: FILE columns last, every row as wide as
/// the header, every FILE present relative to the csv's directory. Throws
/// std::runtime_error saying what is wrong.
CinemaTable read_cinema_csv(const std::filesystem::path& csv);

}  // namespace cinesched
