#include "study/synth_trace.hpp"

#include <tbb/task_arena.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <barrier>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>
#include <optional>
#include <thread>

#include "render/decomposition.hpp"
#include "render/mesh_file.hpp"
#include "render/renderer.hpp"
#include "tasks/job.hpp"

namespace cinesched {
namespace {

/// Seconds rounded to whole nanoseconds: the clock's resolution, and it keeps
/// the trace file short (0.001234567 rather than 17 digits of noise).
double round_ns(double seconds) { return std::round(seconds * 1e9) / 1e9; }

/// What every block of every rank count is built from.
struct Scene {
  Box domain;
  std::vector<View> views;
  std::optional<TriangleMesh> mesh_file;  // a mesh workload's whole file, read once
};

/// The triangles `rank` owns: build_workload, except that a mesh file is read
/// once instead of once per block (build_workload would re-read it; the
/// partition of the same triangles is the same).
TriangleMesh block_mesh(const SynthTraceConfig& c, const Scene& scene, const Decomposition& d,
                        int rank) {
  if (scene.mesh_file) return partition_mesh(*scene.mesh_file, d, rank);
  return build_workload(c.workload, d, rank);
}

/// What one worker keeps between blocks: its images, allocated (and so first
/// touched) once, outside every timed render, as a real run's setup does.
struct Worker {
  Image measured, full;
};

/// Runs work(item, worker) for items 0..count-1 on `threads` threads, each
/// inside its own 1-thread oneTBB arena: Renderer's parallel_for then runs on
/// the calling thread alone, as on one MPI rank per core. The first exception
/// stops the others and is rethrown.
template <class Work>
void on_single_thread_workers(int threads, std::size_t count, const Work& work) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto body = [&] {
    // One slot, taken by this thread: no oneTBB worker joins the arena.
    tbb::task_arena arena(1);
    arena.execute([&] {
      Worker worker;
      for (std::size_t k; !failed && (k = next++) < count;) {
        try {
          work(k, worker);
        } catch (...) {
          std::lock_guard lock(error_mutex);
          if (!error) error = std::current_exception();
          failed = true;
        }
      }
    });
  };
  {
    std::vector<std::jthread> pool;
    const std::size_t n =
        std::min<std::size_t>(std::max(threads, 1), std::max<std::size_t>(count, 1));
    for (std::size_t t = 0; t < n; ++t) pool.emplace_back(body);
  }
  if (error) std::rethrow_exception(error);
}

/// CPU seconds of the calling thread: the render runs on it alone (a 1-thread
/// arena), so this is its single-thread cost, without the time other
/// processes on the machine held the core. Wall time would charge a render
/// preempted for one scheduler slice (milliseconds) that slice, multiplied by
/// the scale afterwards.
double thread_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

/// CPU seconds `work` takes on the calling thread.
template <class Work>
double timed(const Work& work) {
  const double t0 = thread_seconds();
  work();
  return thread_seconds() - t0;
}

/// CPU seconds of rendering `view` into `image` and of clearing it again, as
/// the next reset() of a pooled image does: what SampleScaling::cost stands for.
double timed_render(const Renderer& renderer, const View& view, Image& image) {
  return timed([&] { renderer.render(view, image); }) +
         timed([&] { image.reset(image.type(), image.width(), image.height()); });
}

/// The median of clearing a full-size image every pixel of which was
/// written. The clear is bound by memory bandwidth, which the cores share:
/// every worker clears at once, as every rank of a run renders at once (one
/// worker alone measured it up to 2x faster).
double measure_background_fill(const SynthTraceConfig& c) {
  constexpr int kFills = 7;
  // As many as will measure blocks side by side.
  const int most_blocks =
      c.rank_counts.empty() ? 1 : *std::max_element(c.rank_counts.begin(), c.rank_counts.end());
  const int workers = std::clamp(c.threads, 1, std::max(1, most_blocks));
  std::barrier together(workers);
  std::mutex times_mutex;
  std::vector<double> times;
  on_single_thread_workers(workers, std::size_t(workers), [&](std::size_t, Worker&) {
    try {
      Image full(c.type, c.width, c.height);  // its first touch, not timed
      for (int k = 0; k < kFills; ++k) {
        (void)full.depth();  // as if written: written() is the whole image
        together.arrive_and_wait();
        const double t = timed([&] { full.reset(c.type, c.width, c.height); });
        std::lock_guard lock(times_mutex);
        times.push_back(t);
      }
    } catch (...) {
      together.arrive_and_drop();  // the others must not wait for this one
      throw;
    }
  });
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  return times[times.size() / 2];
}

RankCosts measure_block(const SynthTraceConfig& c, const Scene& scene, const Decomposition& d,
                        int rank, const SampleScaling& scaling, Worker& worker) {
  RankCosts out;
  out.render_costs.assign(c.images, 0.0);
  out.active_pixels.assign(c.images, 0);
  out.written_pixels.assign(c.images, 0);
  out.written_first.assign(c.images, 0);
  std::optional<Renderer> renderer;
  {
    TriangleMesh mesh = block_mesh(c, scene, d, rank);
    out.triangles = mesh.triangle_count();
    if (out.triangles == 0) return out;  // cost 0, no active pixels: see RankCosts
    renderer.emplace(mesh);
  }  // Embree copied the triangles: do not hold them twice while rendering.
  if (worker.measured.pixels() == 0) {
    worker.measured = Image(c.type, c.measured_width, c.measured_height);
  }
  // Whole passes over the views rather than repeats back to back: each
  // render follows another view's, as in a real run.
  std::vector<double> fastest(c.images, std::numeric_limits<double>::infinity());
  std::vector<RenderSample> samples(c.images);
  for (int pass = 0; pass < std::max(1, c.repeat); ++pass) {
    for (int i = 0; i < c.images; ++i) {
      // The sample is the same in every pass (renders are deterministic).
      fastest[i] = std::min(fastest[i], timed([&] {
                              samples[i] = renderer->render_sample(scene.views[i], worker.measured,
                                                                   c.ray_sample);
                            }));
    }
  }
  for (int i = 0; i < c.images; ++i) {
    out.render_costs[i] = round_ns(scaling.cost(fastest[i], samples[i]));
    out.active_pixels[i] = scaling.active_pixels(samples[i]);
    out.written_pixels[i] = scaling.written_pixels(samples[i]);
    out.written_first[i] = scaling.written_first(samples[i]);
  }
  return out;
}

/// Blocks of `trace` to render again at full size: the `each` costliest and
/// the `each` around the median, among the blocks with geometry (the median
/// of all blocks is an empty one for most workloads), without repeats.
/// "Costliest" is ranked by what makes a block costly, the pixels it covers
/// over all views (then its triangles), not by measured seconds: on a shared
/// machine the largest measurements are the ones noise inflated most.
std::vector<int> check_blocks(const RankCountTrace& trace, int each) {
  std::vector<int> ranks;
  std::vector<std::int64_t> pixels(trace.per_rank.size());
  for (std::size_t p = 0; p < trace.per_rank.size(); ++p) {
    const auto& active = trace.per_rank[p].active_pixels;
    pixels[p] = std::accumulate(active.begin(), active.end(), std::int64_t(0));
    if (trace.per_rank[p].triangles > 0) ranks.push_back(int(p));
  }
  std::stable_sort(ranks.begin(), ranks.end(), [&](int a, int b) {
    if (pixels[a] != pixels[b]) return pixels[a] > pixels[b];
    return trace.per_rank[a].triangles > trace.per_rank[b].triangles;
  });
  std::vector<int> chosen;
  auto add = [&](int p) {
    if (std::find(chosen.begin(), chosen.end(), p) == chosen.end()) chosen.push_back(p);
  };
  const int n = int(ranks.size());
  for (int k = 0; k < std::min(each, n); ++k) add(ranks[k]);
  const int first_median = std::max(0, n / 2 - each / 2);
  for (int k = first_median; k < std::min(n, first_median + each); ++k) add(ranks[k]);
  return chosen;
}

/// The views of one block to render at full size: the one where it covers
/// the most pixels and the median one by that count (the first drive eq. 1's
/// maxima, the second is typical). Chosen by pixels, which are exact, not by
/// measured cost: the costliest measurement is the one most likely to have
/// been slowed by noise, and the check would measure that noise instead of
/// the scaling rule.
std::vector<int> check_views(const RankCosts& costs) {
  std::vector<int> order(costs.active_pixels.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return costs.active_pixels[a] > costs.active_pixels[b]; });
  std::vector<int> views{order.front()};
  if (order.size() > 1) views.push_back(order[order.size() / 2]);
  return views;
}

}  // namespace

double RankCountTrace::sum_of_max() const {
  if (per_rank.empty()) return 0;
  double total = 0;
  for (std::size_t i = 0; i < per_rank.front().render_costs.size(); ++i) {
    double worst = 0;
    for (const RankCosts& r : per_rank) worst = std::max(worst, r.render_costs[i]);
    total += worst;
  }
  return total;
}

double RankCountTrace::max_of_sum() const {
  double worst = 0;
  for (const RankCosts& r : per_rank) {
    worst = std::max(worst, std::accumulate(r.render_costs.begin(), r.render_costs.end(), 0.0));
  }
  return worst;
}

int RankCountTrace::ranks_with_geometry() const {
  return int(std::count_if(per_rank.begin(), per_rank.end(),
                           [](const RankCosts& r) { return r.triangles > 0; }));
}

double RankCountTrace::max_over_mean_triangles() const {
  double sum = 0, worst = 0;
  for (const RankCosts& r : per_rank) {
    sum += double(r.triangles);
    worst = std::max(worst, double(r.triangles));
  }
  return sum > 0 ? worst / (sum / double(per_rank.size())) : 0;
}

void default_measured_size(int width, int height, int long_side, int& measured_width,
                           int& measured_height) {
  const int longest = std::max(width, height);
  if (longest <= long_side) {
    measured_width = width;
    measured_height = height;
    return;
  }
  const double s = double(long_side) / longest;
  measured_width = std::max(1, int(std::lround(width * s)));
  measured_height = std::max(1, int(std::lround(height * s)));
}

bool same_aspect(int width, int height, int w, int h) {
  // |h / w - height / width| below one pixel of the short side, in integers.
  const std::int64_t cross = std::int64_t(h) * width - std::int64_t(w) * height;
  return std::abs(cross) < std::max(width, height);
}

double SampleScaling::traced_fraction(const RenderSample& s) const {
  return s.sampled_pixels > 0 ? double(s.sampled_pixels) / double(s.tile_pixels) : 1.0;
}

// Both sizes' tiles are 16 pixels: the traced tiles' share of the image is
// taken as the same at both (it differs by the rounding of the footprint).
double SampleScaling::cost(double sample_seconds, const RenderSample& s) const {
  const double traced_share =
      std::min(1.0, double(s.tile_pixels) / std::max(1.0, double(measured_pixels)));
  return fill_seconds * traced_share + sample_seconds / traced_fraction(s) * pixel_scale;
}

std::int64_t SampleScaling::active_pixels(const RenderSample& s) const {
  return std::llround(double(s.sampled_hits) / traced_fraction(s) * pixel_scale);
}

std::int64_t SampleScaling::written_first(const RenderSample& s) const {
  const std::int64_t full = std::llround(double(measured_pixels) * pixel_scale);
  return std::clamp<std::int64_t>(std::llround(double(s.written_first) * pixel_scale), 0,
                                  full - written_pixels(s));
}

std::int64_t SampleScaling::written_pixels(const RenderSample& s) const {
  return std::min(std::llround(double(s.written_pixels) * pixel_scale),
                  std::llround(double(measured_pixels) * pixel_scale));
}

SynthTraceConfig synth_trace_config(const Job& job, int measured_width, int measured_height,
                                    std::vector<int> rank_counts) {
  return {.workload = job.workload,
          .camera = job.camera,
          .images = job.images,
          .type = job.type,
          .width = job.width,
          .height = job.height,
          .measured_width = measured_width,
          .measured_height = measured_height,
          .cells = job.cells,
          .compositor = job.compositor,
          .rank_counts = std::move(rank_counts)};
}

SynthTrace measure_synth_trace(const SynthTraceConfig& c, const SynthTraceProgressFn& progress) {
  SynthTrace trace;
  trace.config = c;
  trace.scale = double(c.width) * c.height / (double(c.measured_width) * c.measured_height);
  Scene scene;
  // As a real run: the unit box, or a mesh file's bounds; views for the full
  // size (only its aspect matters to them), the same for every rank count.
  scene.domain = job_domain();
  if (c.workload.kind == WorkloadKind::mesh) {  // read once, for its bounds and its triangles
    scene.mesh_file = read_mesh(c.workload.mesh_path);
    scene.domain = mesh_domain(*scene.mesh_file);
  }
  scene.views = make_views(c.camera, c.images, scene.domain, c.width, c.height);
  if (!scene.views.empty()) trace.background_fill = measure_background_fill(c);
  const SampleScaling scaling{
      .fill_seconds = trace.background_fill,
      .pixel_scale = trace.scale,
      .measured_pixels = std::int64_t(c.measured_width) * c.measured_height};

  // One report at a time, in order: a display never sees 511 after 512.
  std::mutex report_mutex;
  auto report = [&](std::size_t phase, int ranks, std::size_t& done, std::size_t total) {
    std::lock_guard lock(report_mutex);
    ++done;
    if (progress) progress({phase, ranks, done, total});
  };

  for (std::size_t phase = 0; phase < c.rank_counts.size(); ++phase) {
    const int ranks = c.rank_counts[phase];
    const Decomposition d(ranks, c.cells, scene.domain);
    RankCountTrace rc;
    rc.ranks = ranks;
    rc.per_rank.resize(ranks);
    std::size_t done = 0;
    on_single_thread_workers(c.threads, std::size_t(ranks), [&](std::size_t p, Worker& w) {
      rc.per_rank[p] = measure_block(c, scene, d, int(p), scaling, w);
      report(phase, ranks, done, std::size_t(ranks));
    });
    trace.rank_counts.push_back(std::move(rc));

    if (phase != 0) continue;
    // The scaling check, on the first rank count: the same blocks and views
    // at full size, under the same conditions (workers side by side).
    const RankCountTrace& first = trace.rank_counts.front();
    const std::vector<int> blocks = check_blocks(first, c.check_blocks_each);
    std::vector<std::vector<ScalingCheck>> checks(blocks.size());
    std::size_t checked = 0;
    on_single_thread_workers(c.threads, blocks.size(), [&](std::size_t k, Worker& w) {
      const int rank = blocks[k];
      std::optional<Renderer> renderer;
      renderer.emplace(block_mesh(c, scene, d, rank));
      if (w.full.pixels() == 0) w.full = Image(c.type, c.width, c.height);
      const std::vector<int> views = check_views(first.per_rank[rank]);
      std::vector<double> fastest(views.size(), std::numeric_limits<double>::infinity());
      for (int pass = 0; pass < std::max(1, c.repeat); ++pass) {
        for (std::size_t v = 0; v < views.size(); ++v) {
          fastest[v] = std::min(fastest[v], timed_render(*renderer, scene.views[views[v]], w.full));
        }
      }
      for (std::size_t v = 0; v < views.size(); ++v) {
        checks[k].push_back({.rank = rank,
                             .image = views[v],
                             .measured_full_seconds = round_ns(fastest[v]),
                             .scaled_seconds = first.per_rank[rank].render_costs[views[v]]});
      }
      report(c.rank_counts.size(), ranks, checked, blocks.size());
    });
    for (auto& block : checks) {
      trace.scaling_check.insert(trace.scaling_check.end(), block.begin(), block.end());
    }
  }
  return trace;
}

}  // namespace cinesched
