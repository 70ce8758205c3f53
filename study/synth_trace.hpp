#pragma once
/// @brief Synthetic traces: every rank's render costs R(p,i) of P-rank runs, in one process.
///
/// A P-rank run of the paper renders, on each rank p, its block of the global
/// cell grid for every view i, single-threaded (one MPI rank per core, no
/// threading). measure_synth_trace reproduces exactly that per block, with no
/// MPI: the same Decomposition, build_workload and make_views as a P-rank run,
/// one BVH per block built and rendered inside a 1-thread oneTBB arena, each
/// render timed alone by the thread's CPU clock (the fastest of `repeat`
/// passes over the views). `threads` such arenas run blocks side by side; a block's
/// BVH lives only while its views render, so memory holds `threads` BVHs.
///
/// Scaling rule: each render is a Renderer::render_sample(), one tile in
/// `ray_sample` of those the render would trace, at
/// measured_width x measured_height (the full size unless reduced, same
/// aspect). Its time over the share it sampled, times
/// scale = (width * height) / (measured_width * measured_height), stands
/// for the traced tiles; clearing those tiles again when the image is reused
/// (Image::reset) adds their share of a full-size image's clear, measured
/// with every worker clearing at once (see SampleScaling). The tiles the
/// footprint misses cost nothing. scaling_check renders a few blocks whole
/// at the full size, and clears their images,
/// to show how far that holds: reduced sizes overstate the traced rays
/// (a packet's rays spread over more triangles).
///
/// Example (the paper's phase 2 ranks):
///   SynthTraceConfig c{.images = 40, .width = 1024, .height = 1024, ...,
///                      .rank_counts = {512, 729, 1000}};
///   SynthTrace t = measure_synth_trace(c, nullptr);
///   t.rank_counts[0].sum_of_max();  // Algorithm 1's render time, eq. (1)
#include <cstdint>
#include <functional>
#include <vector>

#include "render/camera.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"
#include "tasks/job.hpp"

namespace cinesched {

struct SynthTraceConfig {
  WorkloadSpec workload;
  CameraSetKind camera = CameraSetKind::cinema;
  int images = 40;
  ImageType type = ImageType::static_color;
  int width = 1024, height = 1024;                    // the run's resolution
  int measured_width = 1024, measured_height = 1024;  // what is rendered
  /// Renderer::render_sample's stride: one tile in this many of those a
  /// render traces is traced (1, 2, 4, 8 or 16).
  int ray_sample = 4;
  int cells = 512;  // per axis of the whole domain
  /// Not measured (renders do not depend on it): recorded in the file as
  /// the compositor replay assumes unless told another.
  CompositeOptions compositor;
  std::vector<int> rank_counts;
  int threads = 1;
  /// Each render is timed this many times, in as many passes over the views,
  /// and the fastest kept. The thread's CPU clock already leaves out time the
  /// thread was descheduled; this removes the rest (a stalled virtual CPU:
  /// ~0.2% of renders here took 100x their time), which the scale would
  /// otherwise multiply.
  int repeat = 3;
  /// Blocks the scaling check renders at full size: this many costliest and
  /// as many median ones (by pixels covered over all views) of the first
  /// rank count.
  int check_blocks_each = 4;
};

/// One rank of a P-rank run. A rank without triangles costs 0 and has no
/// active pixels: it is not rendered (a real run would only clear an image).
struct RankCosts {
  std::uint64_t triangles = 0;
  std::vector<double> render_costs;          // per view, single-thread seconds at full size
  std::vector<std::int64_t> active_pixels;   // per view, non-background pixels at full size
  std::vector<std::int64_t> written_pixels;  // per view, Image::written_span() at full size
  std::vector<std::int64_t> written_first;   // per view, the index of that span's first pixel
};

struct RankCountTrace {
  int ranks = 0;
  std::vector<RankCosts> per_rank;  // indexed by rank

  /// sum_i max_p R(p,i): Algorithm 1's render time (paper eq. 1).
  double sum_of_max() const;
  /// max_p sum_i R(p,i): the render time of Algorithms 2-4 (eqs. 2-4).
  double max_of_sum() const;
  int ranks_with_geometry() const;
  /// Largest triangle count over the mean over all P ranks (0 if none has any).
  double max_over_mean_triangles() const;
};

/// One view of one block of the first rank count, rendered at full size too.
struct ScalingCheck {
  int rank = 0;
  int image = 0;
  double measured_full_seconds = 0;
  double scaled_seconds = 0;  // what the trace holds for it
  double ratio() const { return scaled_seconds > 0 ? measured_full_seconds / scaled_seconds : 0; }
};

/// How a render's cost and active pixels at full size follow from a
/// Renderer::render_sample() at the measured size.
struct SampleScaling {
  double fill_seconds = 0;  // clearing a full-size image written all over
  double pixel_scale = 1;   // (width * height) / (measured_width * measured_height)
  std::int64_t measured_pixels = 0;

  /// The clear of the tiles the render traces, plus the sample's time over
  /// the share of those tiles it traced, times the pixel scale.
  double cost(double sample_seconds, const RenderSample& sample) const;
  /// The sample's hits scaled the same way.
  std::int64_t active_pixels(const RenderSample& sample) const;
  /// The render's written span, scaled to the full size.
  std::int64_t written_pixels(const RenderSample& sample) const;
  /// Where that span starts, scaled so that it ends within the full size.
  std::int64_t written_first(const RenderSample& sample) const;
  /// sampled_pixels over tile_pixels (1 when nothing was traced).
  double traced_fraction(const RenderSample& sample) const;
};

struct SynthTrace {
  SynthTraceConfig config;
  double scale = 1;            // (width * height) / (measured_width * measured_height)
  double background_fill = 0;  // seconds of clearing a full-size image written all over
  std::vector<RankCountTrace> rank_counts;
  std::vector<ScalingCheck> scaling_check;
};

/// What measure_synth_trace reports after each block (from worker threads,
/// one call at a time, `done` increasing). `phase` is the rank count's index, or rank_counts.size()
/// for the scaling check; `done` of `total` items of that phase.
struct SynthTraceProgress {
  std::size_t phase = 0;
  int ranks = 0;
  std::size_t done = 0, total = 0;
};
using SynthTraceProgressFn = std::function<void(const SynthTraceProgress&)>;

/// The config measuring `job`'s render costs (its workload, camera set,
/// images, type, size and cells) at `rank_counts`, rendered at
/// measured_width x measured_height; the other settings keep their defaults.
SynthTraceConfig synth_trace_config(const Job& job, int measured_width, int measured_height,
                                    std::vector<int> rank_counts);

/// Measures every rank count of `config` (validated by the caller: rank counts
/// the cells can be split into, a measured size no larger than the full one).
/// Throws what the workload or the renderer throws.
SynthTrace measure_synth_trace(const SynthTraceConfig& config,
                               const SynthTraceProgressFn& progress);

/// The reduced size used when none is asked for: the full size scaled so its
/// long side is `long_side` pixels (unchanged if already no larger).
void default_measured_size(int width, int height, int long_side, int& measured_width,
                           int& measured_height);

/// Whether w x h has the aspect ratio of width x height to within one pixel
/// of rounding, so that the views (made for the full size) are not distorted.
bool same_aspect(int width, int height, int w, int h);

}  // namespace cinesched
