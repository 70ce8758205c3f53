#pragma once
/// @brief recolour_database: a static, browsable copy of an explorable Cinema database.
///
/// Explorable images keep depth, scalar and normal so that they can be
/// coloured afterwards; browsers show none of them. This writes a database
/// of PNG images coloured by a map over a range (render/recolour.hpp), with
/// the same data.csv rows (FILE names ending in .png), a recolour.json saying
/// what was done, and the viewer (tasks/cinema_viewer.hpp). The output follows
/// the rules of tasks/database_directory.hpp: staged, sealed in one rename,
/// never over anything this program did not write.
#include <array>
#include <filesystem>
#include <optional>

#include "render/colour_map.hpp"

namespace cinesched {

struct RecolourOptions {
  bool flat = false;  // the base colour instead of the scalar's
  ColourMap map = ColourMap::viridis;
  /// Unset: the least and greatest scalar of every image's hit pixels.
  std::optional<std::array<float, 2>> range;
};

struct RecolourReport {
  int images = 0;
  std::array<float, 2> range{0, 1};  // the range the map spanned
};

/// Recolours the database `db` into `out` (on one process). Throws
/// std::invalid_argument, before writing anything, if `db` has no readable
/// data.csv with phi, theta and a FILE column of OpenEXR images, or `out` is
/// `db`, inside it, or may not receive a database; std::runtime_error if an
/// image cannot be read or written (`out` is then left as it was).
RecolourReport recolour_database(const std::filesystem::path& db, const std::filesystem::path& out,
                                 const RecolourOptions& options);

}  // namespace cinesched
