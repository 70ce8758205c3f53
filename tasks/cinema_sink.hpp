#pragma once
/// @brief CinemaSink: one Cinema Spec D database across a Session's time steps.
///
/// data.csv has the columns `time,view,phi,theta,FILE` and one row per image
/// of every step so far; images are named by time and view
/// (`time_0.500000_view_0003.png`). After each step the database at `dir`
/// is replaced atomically by one that holds every step so far (earlier
/// images are hard-linked, not copied): at every instant `dir` holds the
/// database of the last completed step, and a failed or killed step leaves
/// it as it was (tasks/database_directory.hpp). The first step refuses a
/// `dir` that is neither absent, empty, nor a database this program wrote,
/// and replaces such a database. Rank 0 holds `<dir>.lock` while the sink
/// lives; every rank writes the images it owns, so `dir` must be on a file
/// system every rank sees.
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

struct CinemaSinkOptions {
  /// time_steps: the layout above. one_image_set: one step's images named
  /// `image_0007.png`, data.csv `image,phi,theta,FILE` (the CLI's
  /// databases); each step replaces the database instead of growing it.
  enum class Layout { time_steps, one_image_set };
  Layout layout = Layout::time_steps;
  bool write_images = true;  // false: no image files and no data.csv (measuring runs)
  /// false: end_step stages but does not seal; the caller seals with
  /// seal(), adding files of its own (the CLI's run.json).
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
  struct Row {
    std::int64_t cycle;
    float phi, theta;
    std::string file;
  };

  void seal_locked(const StepInfo* step, const std::map<std::string, std::string>& files,
                   const Logger& log);
  std::string file_name(const StepInfo& step, int view) const;
  void write_data_csv(const StepInfo& step);

  std::filesystem::path dir_;
  CinemaSinkOptions options_;
  std::filesystem::path staging_;  // this step's, on every rank
  // Rank 0 only:
  std::unique_ptr<OutputLock> lock_;
  std::unique_ptr<StagedDatabase> staged_;
  bool sealed_once_ = false;
  std::map<std::pair<double, int>, Row> rows_;         // by (time, view): every sealed image
  std::map<std::pair<double, int>, Row> staged_rows_;  // the same with the staged step
};

/// File name of `view`'s image at `time` in a CinemaSink database.
std::string cinema_image_name(double time, int view, ImageType type);

}  // namespace cinesched
