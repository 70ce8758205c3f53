#pragma once
/// @brief Job: everything a run needs to know, before any policy looks at it.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "composite/compositor.hpp"
#include "render/camera.hpp"
#include "render/colour_map.hpp"
#include "render/image.hpp"
#include "render/workload.hpp"
#include "runtime/memory_budget.hpp"
#include "tasks/plan_request.hpp"

namespace cinesched {

struct MeasuredRun;

/// Some views of a camera set: a resumed run renders only those a killed
/// run did not write (tasks/resume.hpp).
struct ViewSubset {
  int of = 0;                // the camera set's size
  std::vector<int> numbers;  // ascending, each in [0, of)
};

/// How a job's static images are coloured (explorable images record the
/// scalar itself, to be coloured later).
struct JobColouring {
  bool by_scalar = true;  // false: one base colour
  ColourMap map = ColourMap::viridis;
  /// The scalar range the map spans; unset: the scalar's range over every
  /// rank's triangles (job_colouring in tasks/workload_step.hpp).
  std::optional<std::array<float, 2>> range;
};

struct Job {
  WorkloadSpec workload;
  int cells = 64;  // per axis of the whole domain
  CameraSetKind camera = CameraSetKind::cinema;
  int images = 20;  // images this job renders: the plan's
  /// Unset: image i is view i of a camera set of `images`. Set: image i is
  /// view `subset->numbers[i]` of a set of `subset->of` (images == numbers.size()).
  std::optional<ViewSubset> subset;
  int width = 256;
  int height = 256;
  ImageType type = ImageType::static_color;
  JobColouring colouring;
  CompositeOptions compositor;
  std::uint64_t budget_bytes = kUnlimitedBytes;  // per rank
  /// An earlier run of this job (--costs: a trace, run.json or synth-trace),
  /// whose costs `adaptive` replays; see tasks/measured_run.hpp.
  std::shared_ptr<const MeasuredRun> measured;
  std::filesystem::path out;  // Cinema database directory; empty = keep images in memory

  std::uint64_t image_bytes() const { return cinesched::image_bytes(type, width, height); }
  /// The size of the camera set the images are views of.
  int camera_set_size() const { return subset ? subset->of : images; }
  /// Which view of that set image `i` is.
  int view_number(int i) const { return subset ? subset->numbers.at(i) : i; }
  /// What a policy plans this job from on `ranks` ranks.
  PlanRequest plan_request(int ranks) const;
};

/// A Job of the request's images, compositor and budget, with no scene: what
/// a MeasuredRun of a request records as its job (tasks/measured_run.hpp).
Job job_of_request(const PlanRequest& request);

/// The whole-domain box every workload and camera set is defined over.
Box job_domain();

/// A job's factors as the CLI's flags and a study's config spell them.
struct JobFactors {
  std::string workload = "imbalanced";  // balanced | imbalanced | slice | isosurface | mesh:PATH
  std::string camera = "cinema";        // cinema | inverse-cinema | surface
  int images = 20;
  std::string type = "static";  // static | explorable
  std::string resolution = "256x256";
  int cells = 64;
  std::string compositor = "direct-send";
  std::string budget = "unlimited";  // parse_bytes forms
};

/// The Job of `factors` (no costs, no output). Throws std::invalid_argument
/// naming the field if a value is malformed.
Job job_from_factors(const JobFactors& factors);

/// The longest side --resolution allows.
inline constexpr int kMaxImageSide = 16384;

/// "WxH" with both sides in 1..kMaxImageSide: true with `width` and `height` set,
/// or false (and either may have been written).
bool parse_resolution(const std::string& text, int& width, int& height);

/// The most --cells there are: more would not fit a block of one rank.
inline constexpr int kMaxCells = 4096;

/// Why `cells` per axis cannot be split over `ranks` ranks (every block needs
/// a cell per axis), naming --cells and the range allowed, or "". The one
/// check of every subcommand that decomposes for a rank count.
std::string cells_problem(int cells, int ranks);

}  // namespace cinesched
