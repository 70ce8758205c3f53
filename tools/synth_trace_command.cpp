// `cinesched synth-trace`: the render costs R(p,i) of P-rank runs, measured in one process.
#include <spdlog/spdlog.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include "render/decomposition.hpp"
#include "render/mesh_file.hpp"
#include "study/rank_counts.hpp"
#include "study/synth_trace.hpp"
#include "study/synth_trace_file.hpp"
#include "tools/commands.hpp"
#include "tools/job_options.hpp"
#include "tools/progress_line.hpp"

namespace cinesched {
namespace {

using Clock = std::chrono::steady_clock;

// Sum over rank counts of ranks x images kept in memory (16 bytes each):
// beyond this a run would exhaust memory after hours of measuring.
constexpr double kMaxEntries = 5e7;

constexpr const char* kCellsHelp =
    "cells per axis of the whole domain, the same for every rank count, 1..4096; every block "
    "needs at least one per axis. Default 512 = 32 x 16: 32^3 cells per block at 16^3 = 4096 "
    "ranks (the paper's phase-2 size per rank), 64^3 at 8^3 = 512. The paper's 2048^3 elements "
    "(256^3 per rank on 512 ranks) would be 64x the triangles to build, per rank count; a "
    "ray's cost grows with the log of the triangles, so cost ratios barely change";

constexpr const char* kFooter =
    "Each rank count P is decomposed as a P-rank run would be (same cell grid, workload per "
    "block, views). Each block is built, then rendered for every view in a 1-thread oneTBB "
    "arena and timed by the thread's CPU clock: single-thread seconds, as the paper ran one MPI "
    "rank per core, not counting time other processes held the core. --threads workers measure "
    "blocks side by side, one BVH each at a time.\n"
    "Scaling rule: each render traces only the tiles it samples (--ray-sample N: one 16x16 "
    "tile in N of those the render traces, all of them when fewer than 4N, at "
    "--measure-resolution w x h, the full size by default) and writes nothing else. Its time is "
    "divided by the share of the traced tiles' pixels it sampled and multiplied by (W*H)/(w*h). A "
    "render writes only the tiles "
    "its footprint overlaps, and a pooled image is cleared only where it was written, so the "
    "traced tiles also add their share of clearing a full-size image, measured with every "
    "worker clearing at once (the clear is bound by memory bandwidth, which the cores share): "
    "cost = clear(W x H) x traced share + sample time / sampled share x (W*H)/(w*h). Tiles "
    "outside the footprint cost nothing. Active pixels are the sample's hits scaled the same "
    "way. Checked on the first rank count: its 4 costliest and 4 median blocks (by pixels "
    "covered) render their fullest and median view whole at W x H, each render timed with the "
    "clear of its image, listed in scaling_check with ratio = measured / scaled. Reduced sizes "
    "overstate the traced rays (a packet's rays spread over more triangles).\n"
    "Blocks without triangles cost 0 and have 0 active pixels: they are not rendered.\n"
    "Output: JSON (\"source\": \"synth-trace\", written atomically) that `cinesched replay` "
    "reads; an existing --out is replaced only if it is such a file.";

std::string problem_cells(const std::vector<int>& ranks, int cells) {
  for (int p : ranks) {
    if (std::string why = cells_problem(cells, p); !why.empty()) {
      return why + "; lower --ranks or raise --cells";
    }
  }
  return {};
}

// "1.23" or "-" when a ratio has no denominator.
std::string ratio_text(double num, double den) {
  return den > 0 ? fmt::format("{:.2f}", num / den) : std::string("-");
}

// Per rank count: its blocks with geometry, their balance and the
// render-only speed-up bound.
void print_rank_counts(const SynthTrace& t) {
  std::cout << fmt::format("{:>6} {:>10} {:>14} {:>14} {:>14} {:>12}\n", "ranks", "with geom",
                           "max/mean tris", "sum-of-max s", "max-of-sum s", "A1/A2-4");
  for (const RankCountTrace& rc : t.rank_counts) {
    const double som = rc.sum_of_max(), mos = rc.max_of_sum();
    std::cout << fmt::format("{:>6} {:>10} {:>14.2f} {:>14.4f} {:>14.4f} {:>12}\n", rc.ranks,
                             rc.ranks_with_geometry(), rc.max_over_mean_triangles(), som, mos,
                             ratio_text(som, mos));
  }
  std::cout << "A1/A2-4 = sum-of-max / max-of-sum: the render-only speed-up bound of "
               "Algorithms 2-4 over Algorithm 1 (paper eqs. 1-4, Figure 4)\n";
}

// The scaled costs against whole renders: the median ratio and the worst.
void print_scaling_check(const SynthTrace& t) {
  std::vector<double> ratios;
  for (const ScalingCheck& s : t.scaling_check) {
    if (s.scaled_seconds > 0) ratios.push_back(s.ratio());
  }
  if (ratios.empty()) {
    std::cout << "scaling check: no block of the first rank count has triangles; nothing to "
                 "check\n";
    return;
  }
  std::sort(ratios.begin(), ratios.end());
  const std::size_t n = ratios.size();
  const double median = n % 2 == 1 ? ratios[n / 2] : 0.5 * (ratios[n / 2 - 1] + ratios[n / 2]);
  // Worst = farthest from 1 either way (a factor 0.5 is as wrong as 2).
  const double worst = *std::max_element(ratios.begin(), ratios.end(), [](double a, double b) {
    return std::abs(std::log(a)) < std::abs(std::log(b));
  });
  std::cout << fmt::format(
      "scaling check ({} views of blocks of the {}-rank run rendered at {}x{}): measured / "
      "scaled median {:.3f}, worst {:.3f}\n",
      n, t.rank_counts.front().ranks, t.config.width, t.config.height, median, worst);
}

void print_summary(const SynthTrace& t, double wall_seconds, const std::string& out) {
  const SynthTraceConfig& c = t.config;
  std::cout << fmt::format(
      "synth-trace: {} workload, {} cameras, {} {} images of {}x{}, {} cells per axis; "
      "compositor {} (recorded for replay, not measured)\n",
      to_string(c.workload), to_string(c.camera), c.images, to_string(c.type), c.width, c.height,
      c.cells, to_string(c.compositor.algorithm));
  std::cout << fmt::format(
      "scaling rule: one traced tile in {} rendered at {}x{}; cost = clear at "
      "{}x{} ({:.3f} ms) x traced share + sample time / share sampled x {:g}; active pixels "
      "likewise\n",
      c.ray_sample, c.measured_width, c.measured_height, c.width, c.height, 1e3 * t.background_fill,
      t.scale);
  print_rank_counts(t);
  print_scaling_check(t);
  std::cout << fmt::format("wall time {:.1f} s; wrote {}\n", wall_seconds, out);
}

// The flags as typed.
struct SynthTraceFlags {
  // The paper's phase 2: imbalanced, cinema, 40 images of 1024^2.
  JobOptions job{.images = 40, .resolution = "1024x1024", .cells = 512};
  std::string ranks = "512..4096";
  std::string measure_resolution;
  int ray_sample = SynthTraceConfig{}.ray_sample;
  int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  int repeat = 3;
  std::string out;
};

void add_synth_trace_flags(CLI::App& cmd, SynthTraceFlags& flags) {
  // The Job flags and their validators are those of `render`; what only
  // matters to compositing, scheduling or a policy is dropped.
  add_job_options(cmd, flags.job, false);
  for (const char* unused : {"--costs", "--budget", "--policy"}) {
    if (CLI::Option* opt = cmd.get_option_no_throw(unused)) cmd.remove_option(opt);
  }
  cmd.get_option("--compositor")
      ->description(
          "direct-send | binary-swap | radix-k: recorded in the file as the compositor "
          "replay assumes unless --compositor tells it another (renders do not depend on it; "
          "the paper and the study use radix-k)");
  cmd.get_option("--cells")->description(kCellsHelp);
  cmd.add_option("--ranks", flags.ranks, "rank counts to measure: " + rank_counts_forms())
      ->capture_default_str()
      ->check(from_parser("RANKS", [](const std::string& v) { parse_rank_counts(v); }));
  cmd.add_option("--measure-resolution", flags.measure_resolution,
                 "wxh rendered instead of --resolution, no larger and of the same aspect (to "
                 "one pixel); costs and active pixels are scaled by (W*H)/(w*h). Default: "
                 "--resolution. A reduced size overstates the cost of hits (a packet's rays "
                 "spread over more triangles): see --ray-sample instead")
      ->check(*cmd.get_option("--resolution")->get_validator());
  cmd.add_option("--ray-sample", flags.ray_sample,
                 "trace one 16x16 tile in N of those a render traces (all when fewer than 4N), "
                 "and scale its time by the share traced: 1 (every ray), 2, 4, 8 or 16")
      ->capture_default_str()
      ->check(CLI::IsMember({1, 2, 4, 8, 16}));
  cmd.add_option("--threads", flags.threads,
                 "blocks measured side by side, each render on one thread, 1..1024 (default: "
                 "the cores)")
      ->check(CLI::Range(1, 1024));
  cmd.add_option("--repeat", flags.repeat,
                 "time each render this many times (in as many passes over the views) and keep "
                 "the fastest, 1..100: a render slowed by the machine (a stalled virtual CPU, "
                 "another process on the core's caches) would otherwise count its lost time "
                 "multiplied by the scale")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd.add_option("--out", flags.out, "the JSON trace file to write")->required();
  cmd.footer(kFooter);
}

// Throws std::invalid_argument unless this is one process: it stands for
// every rank of the runs it measures.
void check_one_process(const Comm& comm) {
  if (comm.size() != 1) {
    throw std::invalid_argument(
        fmt::format("synth-trace measures all ranks of a P-rank run in one process; run it without "
                    "mpiexec (or with -n 1), not on {} ranks",
                    comm.size()));
  }
}

// The reduced size --measure-resolution asks for, checked against `job`'s.
void measured_size(const SynthTraceFlags& flags, const Job& job, SynthTraceConfig& config) {
  if (flags.measure_resolution.empty()) return;
  JobOptions measured = flags.job;
  measured.resolution = flags.measure_resolution;
  const Job m = to_job(measured);
  if (m.width > job.width || m.height > job.height) {
    throw std::invalid_argument(fmt::format(
        "--measure-resolution: {}x{} is larger than --resolution {}x{}; it is the reduced "
        "size to render",
        m.width, m.height, job.width, job.height));
  }
  if (!same_aspect(job.width, job.height, m.width, m.height)) {
    throw std::invalid_argument(fmt::format(
        "--measure-resolution: {}x{} does not have the aspect of --resolution {}x{} (to "
        "one pixel), which the views are made for",
        m.width, m.height, job.width, job.height));
  }
  config.measured_width = m.width;
  config.measured_height = m.height;
}

// Throws std::invalid_argument naming the flags if `config` could not be
// measured to its end or written: more costs than memory holds, a mesh
// file that cannot be read, too few cells for a rank count, an --out that
// is not ours to replace.
void check_measurable(const SynthTraceConfig& config, const Job& job, const std::string& out) {
  double entries = 0;
  for (int p : config.rank_counts) entries += double(p) * config.images;
  if (entries > kMaxEntries) {
    throw std::invalid_argument(fmt::format(
        "--ranks x --images: {:g} costs to hold, more than {:g}; measure fewer rank counts "
        "or images per run",
        entries, kMaxEntries));
  }
  if (job.workload.kind == WorkloadKind::mesh) {
    try {
      read_mesh(job.workload.mesh_path);  // checked before hours of measuring
    } catch (const std::exception& e) {
      throw std::invalid_argument(std::string("--workload: ") + e.what());
    }
  }
  if (std::string why = problem_cells(config.rank_counts, config.cells); !why.empty()) {
    throw std::invalid_argument(why);
  }
  if (std::string why = synth_trace_out_problem(out); !why.empty()) {
    throw std::invalid_argument("--out: " + why);
  }
}

// The config the flags describe; throws std::invalid_argument naming the
// flag for anything wrong, before any output.
SynthTraceConfig config_of(const SynthTraceFlags& flags, const Comm& comm) {
  check_one_process(comm);
  const Job job = to_job(flags.job);
  SynthTraceConfig config =
      synth_trace_config(job, job.width, job.height, parse_rank_counts(flags.ranks));
  config.threads = flags.threads;
  config.repeat = flags.repeat;
  config.ray_sample = flags.ray_sample;
  measured_size(flags, job, config);
  check_measurable(config, job, flags.out);
  return config;
}

// The measurement's progress on one status line: per rank count, its
// blocks and what is left of them and of all rank counts.
class SynthTraceProgressLine {
 public:
  SynthTraceProgressLine(const SynthTraceConfig& config, bool enabled, Clock::time_point started)
      : config_(config),
        line_(stderr, enabled && spdlog::get_level() <= spdlog::level::info),
        phase_start_(started) {
    for (int p : config.rank_counts) total_blocks_ += std::size_t(p);
  }

  void operator()(const SynthTraceProgress& p) {
    const std::size_t counts = config_.rank_counts.size();
    const auto now = Clock::now();
    const double in_phase = std::chrono::duration<double>(now - phase_start_).count();
    if (p.done == p.total) {
      line_.finish(p.phase == counts
                       ? fmt::format("synth-trace: scaling check: {} blocks at {}x{} in {}",
                                     p.total, config_.width, config_.height,
                                     format_duration(in_phase))
                       : fmt::format("synth-trace: {} ranks ({}/{}): {} blocks in {}", p.ranks,
                                     p.phase + 1, counts, p.total, format_duration(in_phase)));
      if (p.phase < counts) {
        block_seconds_ += in_phase;
        blocks_before_ += p.total;
      }
      phase_start_ = now;  // the next phase starts as this one ends
      return;
    }
    const double left = in_phase / double(p.done) * double(p.total - p.done);
    if (p.phase == counts) {
      line_.update([&] {
        return fmt::format("synth-trace: scaling check at {}x{}: {}/{} blocks, {} left",
                           config_.width, config_.height, p.done, p.total, format_duration(left));
      });
      return;
    }
    // All rank counts: at the mean seconds per block so far (a block with
    // geometry traces w*h rays per view whatever P is).
    const std::size_t done_all = blocks_before_ + p.done;
    const double all_left =
        (block_seconds_ + in_phase) / double(done_all) * double(total_blocks_ - done_all);
    line_.update([&] {
      return fmt::format("synth-trace: {} ranks ({}/{}): {}/{} blocks, {} left ({} for all)",
                         p.ranks, p.phase + 1, counts, p.done, p.total, format_duration(left),
                         format_duration(all_left));
    });
  }

 private:
  // Phases run one after the other (rank count 0, the scaling check, rank
  // counts 1, 2, ...) and report in order.
  const SynthTraceConfig& config_;
  ProgressLine line_;
  Clock::time_point phase_start_;
  std::size_t total_blocks_ = 0, blocks_before_ = 0;
  double block_seconds_ = 0;  // time spent in rank-count phases that ended
};

// Measures `config`, writes the file and prints the summary; returns the
// exit code.
int measure_and_write(const SynthTraceConfig& config, const std::string& out, const Comm& comm,
                      Clock::time_point started) {
  try {
    SynthTraceProgressLine progress(config, comm.rank() == 0, started);
    const SynthTrace trace =
        measure_synth_trace(config, [&](const SynthTraceProgress& p) { progress(p); });
    write_synth_trace(out, synth_trace_json(trace));
    print_summary(trace, std::chrono::duration<double>(Clock::now() - started).count(), out);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "cinesched synth-trace: " << e.what() << '\n';
    return kRunFailed;
  }
}

}  // namespace

CommandRunner add_synth_trace_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "synth-trace",
      "measure every rank's render cost R(p,i) of P-rank runs in one process (for replay)");
  auto flags = std::make_shared<SynthTraceFlags>();
  add_synth_trace_flags(*cmd, *flags);
  return [flags](const Comm& comm) {
    const auto started = Clock::now();
    SynthTraceConfig config;
    try {
      config = config_of(*flags, comm);
    } catch (const std::exception& e) {
      if (comm.rank() == 0) std::cerr << "cinesched synth-trace: " << e.what() << '\n';
      return kUsageError;
    }
    return measure_and_write(config, flags->out, comm, started);
  };
}

}  // namespace cinesched
