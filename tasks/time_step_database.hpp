#pragma once
/// @brief The time_steps layout of a Cinema database: it grows by one step at the cost of that
/// step's images alone.
///
///   <dir>/.cinesched-database  {"program": "cinesched", "format": 2, "layout": "time_steps"}
///   <dir>/data.csv             time,cycle,view,phi,theta,FILE: the rows of every completed step
///   <dir>/.data.csv.behind     the data.csv the last step replaced (what the next one appends to)
///   <dir>/images/000000/cycle_000000000012_view_0003.png
///   <dir>/index.html, cinema_viewer.js, data.csv.js: the viewer (tasks/cinema_viewer.hpp),
///                            data.csv.js appended with each step's rows as data.csv
///
/// A step writes its images into the newest image directory (a new one once
/// that holds kImagesPerDirectory images), then publishes them with one
/// rename of a data.csv holding their rows. The file renamed is the data.csv
/// the step before replaced, with the rows of the two steps since appended,
/// so nothing a step does reads or writes what the steps before it wrote.
/// A reader that opens data.csv sees a completed step, and every file it
/// names is complete; the files of a step that never completed are named by
/// no row, and removed when the database is next continued (reopen).
///
/// Local file operations: one rank (the CinemaSink's rank 0) calls them,
/// with the database's OutputLock held.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "render/camera.hpp"
#include "render/image.hpp"

namespace cinesched {

/// Images per directory under images/: a step starts a new directory when
/// the newest holds this many or more (a directory holds at most this many
/// plus one step's images).
inline constexpr int kImagesPerDirectory = 1000;

/// The layout's name in the manifest.
inline constexpr const char* kTimeStepsLayout = "time_steps";

/// Why `dir`, whose manifest names the time_steps layout, holds something
/// that layout never writes (a name of another pattern, a link, a
/// directory where a file belongs), or "". Lists the whole database.
std::string time_steps_layout_problem(const std::filesystem::path& dir);

/// data.csv's time: the shortest text that reads back as the same double,
/// always with a decimal point (Spec D readers type a column from its text).
std::string csv_time(double time);

/// A step image's file name inside its image directory
/// (`cycle_000000000012_view_0003.png`).
std::string time_step_image_name(std::int64_t cycle, int view, ImageType type);

class TimeStepDatabase {
 public:
  /// An empty database in the new (staging) directory `dir`; its manifest
  /// is StagedDatabase::seal's to write.
  static TimeStepDatabase create(const std::filesystem::path& dir);
  /// The sealed database at `dir` continued from `restart_cycle`: its rows
  /// of that cycle and later dropped (data.csv replaced in one rename), then
  /// every image file that no row names removed (theirs, and any a killed
  /// step left). Throws std::invalid_argument if data.csv is damaged or
  /// names a missing file. Appends what it did to `actions`, for the log.
  static TimeStepDatabase reopen(const std::filesystem::path& dir, std::int64_t restart_cycle,
                                 std::vector<std::string>& actions);

  /// Starts a step: throws std::invalid_argument if its cycle or time is
  /// one the database holds or is not finite, else returns the directory
  /// its images go to (absolute; made if missing). Abandons a step begun
  /// and never ended.
  std::filesystem::path begin_step(std::int64_t cycle, double time);
  /// Publishes the step begun: its rows, one per view (image files named
  /// time_step_image_name in the step's directory, written and synced by
  /// their writers), appended to data.csv.
  void commit_step(const std::vector<View>& views, ImageType type);
  /// Removes what the step begun wrote (its files, finished or not).
  void abort_step();

  /// After StagedDatabase::seal moved the database from its staging directory.
  void moved_to(const std::filesystem::path& dir) { dir_ = dir; }
  const std::filesystem::path& dir() const { return dir_; }
  /// Rows in data.csv.
  std::size_t rows() const { return rows_; }

 private:
  struct Step {
    std::int64_t cycle;
    double time;
    int dir_index;       // the image directory it writes into
    bool new_directory;  // made by this step
  };
  explicit TimeStepDatabase(std::filesystem::path dir) : dir_(std::move(dir)) {}
  std::filesystem::path image_dir(int index) const;

  std::filesystem::path dir_;
  std::set<std::int64_t> cycles_;
  std::set<double> times_;
  std::size_t rows_ = 0;
  int newest_dir_ = 0;          // the image directory steps write into
  int images_in_newest_ = 0;    // images the committed rows hold there
  std::string behind_missing_;  // rows data.csv has and .data.csv.behind lacks
  bool behind_valid_ = true;    // false: .data.csv.behind is to be made anew from data.csv
  bool viewer_stale_ = false;   // data.csv.js lacks rows: rewritten whole at the next commit
  std::optional<Step> step_;    // begun, not yet committed or aborted
};

}  // namespace cinesched
