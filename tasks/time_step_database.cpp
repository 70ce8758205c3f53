#include "tasks/time_step_database.hpp"

#include "tasks/cinema_viewer.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <stdexcept>

#include "tasks/database_directory.hpp"
#include "tasks/image_files.hpp"
#include "tasks/shared_directory.hpp"

namespace cinesched {
namespace fs = std::filesystem;
namespace {

constexpr const char* kHeader = "time,cycle,view,phi,theta,FILE";
constexpr const char* kCsv = "data.csv";
// Hidden names beside data.csv, all of them this layout's: the file the next
// step appends to, the second name data.csv has while it is replaced, and a
// data.csv being rebuilt whole (reopen, or after a failed step).
constexpr const char* kBehind = ".data.csv.behind";
constexpr const char* kSwap = ".data.csv.swap";
constexpr const char* kRebuilt = ".data.csv.tmp";
constexpr const char* kImages = "images";

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

std::string errno_text() { return std::strerror(errno); }

bool all_digits(std::string_view s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string_view::npos;
}

// An image directory's name: six digits or more (its index).
bool is_image_dir_name(std::string_view name) { return name.size() >= 6 && all_digits(name); }

std::string image_dir_name(int index) { return fmt::format("{:06d}", index); }

// `cycle_<integer>_view_<digits>.<png|exr>`, or the temporary name a write
// of one uses until it completes (`.cycle_..._view_....png.tmp`,
// runtime/atomic_file.hpp; `.cycle_..._view_....partial.png` before).
bool is_image_file_name(std::string_view name) {
  bool partial = false;
  if (name.starts_with(".")) {
    partial = true;
    name.remove_prefix(1);
    if (name.ends_with(".tmp")) {
      name.remove_suffix(4);
      partial = false;
    }
  }
  if (!name.starts_with("cycle_")) return false;
  name.remove_prefix(6);
  if (name.starts_with("-")) name.remove_prefix(1);
  const std::size_t view = name.find("_view_");
  if (view == std::string_view::npos || !all_digits(name.substr(0, view))) return false;
  name.remove_prefix(view + 6);
  const std::size_t dot = name.find('.');
  if (dot == std::string_view::npos || !all_digits(name.substr(0, dot))) return false;
  name.remove_prefix(dot);
  if (partial) {
    if (!name.starts_with(".partial")) return false;
    name.remove_prefix(8);
  }
  return name == ".png" || name == ".exr";
}

bool is_regular(const fs::directory_entry& e) {
  return e.symlink_status().type() == fs::file_type::regular;
}

bool is_directory(const fs::directory_entry& e) {
  return e.symlink_status().type() == fs::file_type::directory;
}

void write_whole(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text;
  if (!out.flush()) throw std::runtime_error("cannot write " + quoted(path));
}

// Appends `text` to `path` and syncs it; on failure the file is cut back to
// its length before, so it never keeps half a row.
void append_synced(const fs::path& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open " + quoted(path) + ": " + errno_text());
  const off_t before = ::lseek(fd, 0, SEEK_END);
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += std::size_t(n);
  }
  if (done < text.size() || ::fdatasync(fd) != 0) {
    const std::string why = errno_text();
    if (before >= 0 && ::ftruncate(fd, before) != 0) {
      // The caller rebuilds the file from data.csv before it is used again.
    }
    ::close(fd);
    throw std::runtime_error("cannot write " + quoted(path) + ": " + why);
  }
  ::close(fd);
}

// Gives `from` the second name `to` (a hard link; a copy where the file
// system has none).
void second_name(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::remove(to, ec);
  if (::link(from.c_str(), to.c_str()) == 0) return;
  if (errno != EPERM && errno != EXDEV && errno != EMLINK && errno != ENOTSUP) {
    throw std::runtime_error("cannot link " + quoted(from) + " to " + quoted(to) + ": " +
                             errno_text());
  }
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
}

struct ParsedRow {
  std::string line;
  std::int64_t cycle;
  double time;
  int dir_index;
  std::string file;  // relative to the database
};

// data.csv as this layout writes it; throws std::invalid_argument naming
// the line that is not.
std::vector<ParsedRow> read_rows(const fs::path& csv) {
  std::ifstream in(csv);
  if (!in) throw std::invalid_argument("cannot read " + quoted(csv));
  std::string line;
  if (!std::getline(in, line) || line != kHeader) {
    throw std::invalid_argument(quoted(csv) + " does not start with the header '" + kHeader + "'");
  }
  std::vector<ParsedRow> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    auto damaged = [&](const std::string& why) {
      return std::invalid_argument(
          fmt::format("{} line {} ({}): {}", quoted(csv), number, line, why));
    };
    std::vector<std::string_view> cells;
    std::string_view rest(line);
    for (std::size_t comma; (comma = rest.find(',')) != std::string_view::npos;) {
      cells.push_back(rest.substr(0, comma));
      rest.remove_prefix(comma + 1);
    }
    cells.push_back(rest);
    if (cells.size() != 6) throw damaged(fmt::format("{} cells, not 6", cells.size()));
    ParsedRow row{line, 0, 0, 0, std::string(cells[5])};
    const auto [end, ec] =
        std::from_chars(cells[1].data(), cells[1].data() + cells[1].size(), row.cycle);
    if (ec != std::errc() || end != cells[1].data() + cells[1].size())
      throw damaged("the cycle is not an integer");
    const std::string time(cells[0]);
    char* time_end = nullptr;
    row.time = std::strtod(time.c_str(), &time_end);
    if (time.empty() || *time_end != '\0') throw damaged("the time is not a number");
    const fs::path file(row.file);
    auto part = file.begin();
    const bool shaped = std::distance(file.begin(), file.end()) == 3 && *part++ == kImages &&
                        is_image_dir_name((part++)->string()) &&
                        is_image_file_name(part->string()) && !part->string().starts_with(".");
    if (!shaped) throw damaged("FILE is not images/<directory>/<image>");
    row.dir_index = std::stoi(std::next(file.begin())->string());
    rows.push_back(std::move(row));
  }
  return rows;
}

// The viewer's files (tasks/cinema_viewer.hpp), and the temporary name a
// kill during their replacement leaves.
bool is_viewer_file_name(const std::string& name) {
  for (const std::string& f : cinema_viewer_files())
    if (name == f || name == "." + f + ".tmp") return true;
  return false;
}

// The viewer's data.csv.js gains the step's rows as data.csv did; it is
// for browsing only, so a failure here makes it stale (rewritten whole by
// the next step), never fails the step.
bool append_viewer_rows(const fs::path& dir, const std::string& rows) {
  std::string lines;
  std::size_t at = 0;
  while (at < rows.size()) {
    const std::size_t end = rows.find('\n', at);
    lines += data_csv_js_line(std::string_view(rows).substr(at, end - at)) + "\n";
    at = end + 1;
  }
  std::ofstream out(dir / "data.csv.js", std::ios::binary | std::ios::app);
  out << lines;
  return bool(out.flush());
}

}  // namespace

std::string csv_time(double time) {
  std::string text = fmt::format("{}", time);  // the shortest text that reads back exactly
  if (text.find_first_of(".ni") != std::string::npos) return text;  // has a point, or inf/nan
  const std::size_t e = text.find('e');
  if (e == std::string::npos) return text + ".0";
  return text.insert(e, ".0");  // 1e-07 -> 1.0e-07
}

std::string time_step_image_name(std::int64_t cycle, int view, ImageType type) {
  return fmt::format("cycle_{:012d}_view_{:04d}.{}", cycle, view, image_file_extension(type));
}

std::string time_steps_layout_problem(const fs::path& dir) {
  try {
    bool csv = false;
    for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (name == kImages && is_directory(e)) continue;
      if (is_regular(e) && (name == kDatabaseManifest || name == kCsv || name == kBehind ||
                            name == kSwap || name == kRebuilt || is_viewer_file_name(name))) {
        csv = csv || name == kCsv;
        continue;
      }
      return "it holds '" + name + "', which a time_steps database does not have";
    }
    if (!csv) return "its data.csv is missing";
    std::error_code ec;
    if (!fs::exists(fs::symlink_status(dir / kImages, ec))) return {};
    for (const fs::directory_entry& sub : fs::directory_iterator(dir / kImages)) {
      const std::string name = sub.path().filename().string();
      if (!is_directory(sub) || !is_image_dir_name(name))
        return "it holds 'images/" + name + "', which a time_steps database does not have";
      for (const fs::directory_entry& e : fs::directory_iterator(sub.path())) {
        const std::string file = e.path().filename().string();
        // A probe a kill left (shared_directory.hpp) is removed with the orphans.
        if (!is_regular(e) || !(is_image_file_name(file) || file.starts_with(kSharedProbePrefix))) {
          return "it holds 'images/" + name + "/" + file +
                 "', which a time_steps database does not have";
        }
      }
    }
  } catch (const std::exception& e) {
    return std::string("it cannot be listed: ") + e.what();
  }
  return {};
}

TimeStepDatabase TimeStepDatabase::create(const fs::path& dir) {
  fs::create_directory(dir / kImages);
  const std::string header = std::string(kHeader) + "\n";
  write_whole(dir / kCsv, header);
  write_whole(dir / kBehind, header);
  write_cinema_viewer(dir);
  return TimeStepDatabase(dir);
}

TimeStepDatabase TimeStepDatabase::reopen(const fs::path& dir, std::int64_t restart_cycle,
                                          std::vector<std::string>& actions) {
  const std::vector<ParsedRow> all = read_rows(dir / kCsv);
  TimeStepDatabase db(dir);
  std::set<std::string> kept;
  std::map<int, int> images_in;  // image directory -> kept rows there
  std::string text = std::string(kHeader) + "\n";
  for (const ParsedRow& row : all) {
    if (row.cycle >= restart_cycle) continue;
    kept.insert(row.file);
    ++images_in[row.dir_index];
    db.cycles_.insert(row.cycle);
    db.times_.insert(row.time);
    text += row.line + "\n";
  }
  db.rows_ = kept.size();
  if (!images_in.empty()) {
    db.newest_dir_ = images_in.rbegin()->first;
    db.images_in_newest_ = images_in.rbegin()->second;
  }
  // Everything is checked before anything changes: a refusal leaves the
  // database as it was.
  std::vector<fs::path> orphans, image_dirs;
  std::set<std::string> present;
  std::error_code ec;
  if (fs::exists(fs::symlink_status(dir / kImages, ec))) {
    for (const fs::directory_entry& sub : fs::directory_iterator(dir / kImages)) {
      image_dirs.push_back(sub.path());
      for (const fs::directory_entry& e : fs::directory_iterator(sub.path())) {
        const std::string rel = std::string(kImages) + "/" + sub.path().filename().string() + "/" +
                                e.path().filename().string();
        if (kept.contains(rel)) {
          present.insert(rel);
        } else {
          orphans.push_back(e.path());
        }
      }
    }
  }
  for (const std::string& file : kept) {
    if (!present.contains(file)) {
      throw std::invalid_argument(quoted(dir / kCsv) + " names '" + file +
                                  "', which is missing: the database was changed by hand");
    }
  }
  if (kept.size() < all.size()) {
    // Under kRebuilt, the temporary_name of data.csv.
    write_file_atomically(dir / kCsv, text);
    actions.push_back(fmt::format("dropped the {} rows of cycle {} and later from {}",
                                  all.size() - kept.size(), restart_cycle, quoted(dir / kCsv)));
  }
  for (const fs::path& file : orphans) fs::remove(file);
  if (!orphans.empty()) {
    actions.push_back(fmt::format("removed {} image files no row of {} names", orphans.size(),
                                  quoted(dir / kCsv)));
  }
  for (const fs::path& sub : image_dirs) {
    if (fs::is_empty(sub, ec)) fs::remove(sub, ec);
  }
  fs::create_directory(dir / kImages);
  fs::remove(dir / kSwap, ec);
  fs::copy_file(dir / kCsv, dir / kRebuilt, fs::copy_options::overwrite_existing);
  fs::rename(dir / kRebuilt, dir / kBehind);
  write_cinema_viewer(dir);  // its rows as data.csv's, once
  return db;
}

fs::path TimeStepDatabase::image_dir(int index) const {
  return dir_ / kImages / image_dir_name(index);
}

fs::path TimeStepDatabase::begin_step(std::int64_t cycle, double time) {
  abort_step();
  if (!std::isfinite(time))
    throw std::invalid_argument(fmt::format("the step's time is {}; it must be finite", time));
  if (cycles_.contains(cycle)) {
    throw std::invalid_argument(fmt::format(
        "cycle {} is in the database {} already: every step needs a cycle of its own (a run "
        "restarted from a checkpoint continues the database with a restart cycle)",
        cycle, quoted(dir_)));
  }
  if (times_.contains(time)) {
    throw std::invalid_argument(fmt::format(
        "time {} is in the database {} already: every step needs a time of its own (a run "
        "restarted from a checkpoint continues the database with a restart cycle)",
        csv_time(time), quoted(dir_)));
  }
  const bool full = images_in_newest_ >= kImagesPerDirectory;
  const int index = full ? newest_dir_ + 1 : newest_dir_;
  const fs::path dir = image_dir(index);
  const bool made = fs::create_directory(dir);
  step_ = Step{cycle, time, index, made};
  return dir;
}

void TimeStepDatabase::commit_step(const std::vector<View>& views, ImageType type) {
  if (!step_) throw std::logic_error("TimeStepDatabase::commit_step: no step is begun");
  const Step step = *step_;
  std::string rows;
  const std::string time = csv_time(step.time), dir = image_dir_name(step.dir_index);
  for (std::size_t v = 0; v < views.size(); ++v) {
    rows +=
        fmt::format("{},{},{},{:.6f},{:.6f},{}/{}/{}\n", time, step.cycle, v, views[v].phi,
                    views[v].theta, kImages, dir, time_step_image_name(step.cycle, int(v), type));
  }
  // The images' names are durable before a row names them (each writer
  // synced its files' contents).
  if (step.new_directory) sync_path(dir_ / kImages);
  sync_path(image_dir(step.dir_index));
  const fs::path csv = dir_ / kCsv, behind = dir_ / kBehind, swap = dir_ / kSwap;
  if (!behind_valid_) {
    // A step failed mid-publication: the file behind is made anew, once.
    fs::copy_file(csv, dir_ / kRebuilt, fs::copy_options::overwrite_existing);
    fs::rename(dir_ / kRebuilt, behind);
    behind_missing_.clear();
    behind_valid_ = true;
  }
  try {
    append_synced(behind, behind_missing_ + rows);
    second_name(csv, swap);  // the old data.csv lives on, as the next step's file behind
  } catch (...) {
    behind_valid_ = false;
    throw;
  }
  if (::rename(behind.c_str(), csv.c_str()) != 0) {  // the step is published here
    behind_valid_ = false;
    throw std::runtime_error("cannot rename " + quoted(behind) + " to " + quoted(csv) + ": " +
                             errno_text());
  }
  cycles_.insert(step.cycle);
  times_.insert(step.time);
  rows_ += views.size();
  images_in_newest_ =
      step.dir_index == newest_dir_ ? images_in_newest_ + int(views.size()) : int(views.size());
  newest_dir_ = step.dir_index;
  if (viewer_stale_) {
    try {
      write_cinema_viewer(dir_);
      viewer_stale_ = false;
    } catch (const std::exception&) {
    }
  } else {
    viewer_stale_ = !append_viewer_rows(dir_, rows);
  }
  behind_missing_ = std::move(rows);
  step_.reset();
  // Published: what follows only prepares the next step, which rebuilds
  // the file behind if this did not complete.
  if (::rename(swap.c_str(), behind.c_str()) != 0) behind_valid_ = false;
  try {
    sync_path(dir_);
  } catch (const std::exception&) {
    behind_valid_ = false;
  }
}

void TimeStepDatabase::abort_step() {
  if (!step_) return;
  const Step step = *step_;
  step_.reset();
  const std::string mine = fmt::format("cycle_{:012d}_view_", step.cycle);
  const fs::path dir = image_dir(step.dir_index);
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with(mine) || name.starts_with("." + mine)) fs::remove(e.path(), ec);
  }
  if (step.new_directory) fs::remove(dir, ec);  // only if empty
}

}  // namespace cinesched
