#pragma once
/// @brief write_cinema_viewer: the web page every Cinema database gets, to browse it offline.
///
/// index.html and cinema_viewer.js (tasks/viewer/, built into the library)
/// show the database's images: drag or the arrow keys turn the camera (the
/// view nearest the phi and theta asked for), a slider steps through every
/// other parameter (time in a Session's database), and the parameters and
/// file shown are printed under the image. No network: the page works from
/// file://, where browsers let it read no other file, through data.csv.js,
/// which holds data.csv's text.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace cinesched {

/// The files write_cinema_viewer writes, by name.
std::vector<std::string> cinema_viewer_files();

/// Writes the viewer into the database directory `dir`, whose data.csv must
/// be written already. Each file is replaced by a rename, never written
/// through: an earlier step's file hard-linked into `dir` stays as it was.
/// Throws std::runtime_error naming the file that cannot be written.
void write_cinema_viewer(const std::filesystem::path& dir);

/// data.csv.js holds one statement per line of data.csv, so a writer that
/// appends rows to data.csv can append the same rows here instead of
/// rewriting it: this is the statement for `line` (without its newline).
std::string data_csv_js_line(std::string_view line);

}  // namespace cinesched
