#pragma once
/// @brief CinemaSink: one Cinema Spec D database across a Session's time steps.
///
/// The time_steps layout (tasks/time_step_database.hpp) grows by one step
/// at the cost of that step's images alone: images go to
/// `images/000000/cycle_000000000012_view_0003.png` (a new directory every
/// kImagesPerDirectory images), data.csv has the columns
/// `time,cycle,view,phi,theta,FILE` with `time` at full precision, and each
/// step is published by one rename of data.csv. At every instant data.csv
/// is the database of the last completed step; a failed step's files are
/// removed, and a killed step's files (named by no row) when the database
/// is next continued. A step whose cycle or time the database holds
/// already is refused (std::invalid_argument, a bad_input Error in the
/// Session), never written over.
///
/// The first step refuses a `dir` that is neither absent, empty, nor a
/// database this program wrote, and replaces such a database whole (it
/// writes into a staging directory, swapped in atomically when the step
/// completes), unless `restart_cycle` asks to continue it. Rank 0 holds
/// `<dir>.lock` while the sink lives; every rank writes the images it
/// owns, so `dir` must be on a file system every rank sees: the first step
/// proves it before anything renders (tasks/shared_directory.hpp) and is
/// refused as bad input if not.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <cinesched/tasks/image_sink.hpp>

namespace cinesched {

class OutputLock;
class StagedDatabase;
class TimeStepDatabase;

struct CinemaSinkOptions {
  /// time_steps: the layout above. one_image_set: one step's images named
  /// `image_0007.png`, data.csv `image,phi,theta,FILE` (the CLI's
  /// databases); each step replaces the database instead of growing it.
  enum class Layout { time_steps, one_image_set };
  Layout layout = Layout::time_steps;
  /// time_steps: continue the database at `dir` (one this program wrote in
  /// the time_steps layout) as a simulation restarted from a checkpoint at
  /// this cycle does: the first step drops its rows of this cycle and later
  /// with their files (data.csv replaced in one rename) and keeps the rest.
  /// An absent or empty `dir` starts a new database. Unset: the default
  /// above, which replaces the database whole.
  std::optional<std::int64_t> restart_cycle;
  /// one_image_set only: false writes no image files and no data.csv
  /// (measuring runs).
  bool write_images = true;
  /// one_image_set only: false: end_step stages but does not seal; the
  /// caller seals with seal(), adding files of its own (the CLI's run.json).
  bool seal_at_end_of_step = true;
  /// What the images depend on (tasks/resume.hpp resume_job), recorded
  /// with the staged database and in its manifest; may be empty.
  std::string job;
  /// one_image_set: the first step continues the staging directory a
  /// killed run of the same job left, keeping its images; the step's views
  /// are those missing from it.
  struct Continued {
    std::filesystem::path staged;   // find_interrupted's directory
    std::vector<View> all_views;    // the whole camera set, for data.csv
    std::vector<int> view_numbers;  // the image number of each of the step's views
  };
  std::optional<Continued> resume;
};

class CinemaSink : public ImageSink {
 public:
  /// Throws std::invalid_argument for options that do not go together.
  explicit CinemaSink(std::filesystem::path dir, CinemaSinkOptions options = {});
  ~CinemaSink() override;

  void begin_step(const StepInfo& step, const Comm& comm, const Logger& log) override;
  void consume(const StepInfo& step, int view, const Image& image) override;
  void end_step(const StepInfo& step, bool succeeded, const Comm& comm, const Logger& log) override;

  /// With seal_at_end_of_step false, after a step that succeeded: writes
  /// `files` (name -> content) into the staged database and seals it
  /// (collective; rank 0 writes).
  void seal(const Comm& comm, const std::map<std::string, std::string>& files, const Logger& log);

  /// The database's path, absolute.
  const std::filesystem::path& dir() const { return dir_; }

 private:
  void open(const Logger& log);
  void begin_one_image_set();
  void begin_time_step(const Logger& log);
  void end_time_step(const StepInfo& step, bool succeeded, const Logger& log);
  void seal_locked(const StepInfo* step, const std::map<std::string, std::string>& files,
                   const Logger& log);
  std::string file_name(const StepInfo& step, int view) const;
  bool time_steps() const { return options_.layout == CinemaSinkOptions::Layout::time_steps; }

  std::filesystem::path dir_;
  CinemaSinkOptions options_;
  std::filesystem::path step_dir_;  // where this step's images go, on every rank
  bool probed_ = false;             // every rank proved it sees step_dir_ (shared_directory.hpp)
  // Rank 0 only:
  std::unique_ptr<OutputLock> lock_;
  std::unique_ptr<StagedDatabase> staged_;
  bool sealed_once_ = false;
  // time_steps: the database, in staged_ until its first step is sealed,
  // then at dir_.
  std::unique_ptr<TimeStepDatabase> series_;
};

}  // namespace cinesched
