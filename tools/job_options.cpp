#include "tools/job_options.hpp"

#include <fmt/format.h>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "policies/policy.hpp"
#include "tasks/measured_run.hpp"

namespace cinesched {

std::optional<std::array<float, 2>> parse_scalar_range(const std::string& text) {
  if (text == "auto") return std::nullopt;
  const auto fail = [&] {
    return std::invalid_argument(
        "--scalar-range: expected auto or LO,HI with finite numbers LO < HI (for example 0,1), "
        "got '" +
        text + "'");
  };
  const auto comma = text.find(',');
  if (comma == std::string::npos) throw fail();
  std::array<float, 2> range{};
  const char* end = text.data() + text.size();
  const auto a = std::from_chars(text.data(), text.data() + comma, range[0]);
  const auto b = std::from_chars(text.data() + comma + 1, end, range[1]);
  if (a.ec != std::errc() || a.ptr != text.data() + comma || b.ec != std::errc() || b.ptr != end ||
      !std::isfinite(range[0]) || !std::isfinite(range[1]) || !(range[0] < range[1])) {
    throw fail();
  }
  return range;
}

void add_job_options(CLI::App& app, JobOptions& o, bool allow_all) {
  app.add_option("--costs", o.costs,
                 "a trace (--trace), run.json or synth-trace file of an earlier run with the same "
                 "images and ranks: the costs the adaptive policy replays its candidates on")
      ->check(CLI::ExistingFile);
  app.add_option("--workload", o.workload, "balanced | imbalanced | slice | isosurface | mesh:PATH")
      ->capture_default_str()
      ->check(from_parser("WORKLOAD", [](const std::string& v) { parse_workload(v); }));
  app.add_option("--camera", o.camera, "cinema | inverse-cinema | surface")
      ->capture_default_str()
      ->check(from_parser("CAMERA", [](const std::string& v) { parse_camera_set(v); }));
  app.add_option("--images", o.images, "number of images (views), 1..100000")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--type", o.type, "static (RGBA8) | explorable (depth, scalar, normal)")
      ->capture_default_str()
      ->check(CLI::IsMember({"static", "explorable"}));
  app.add_option("--resolution", o.resolution, "WxH, each side 1..16384")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            int w, h;
            return parse_resolution(v, w, h)
                       ? std::string()
                       : "expected WxH with W and H in 1..16384 (for example 512x512), got '" + v +
                             "'";
          },
          "WxH"));
  app.add_option("--cells", o.cells,
                 "cells per axis of the whole domain, 1..4096: at least the block grid's "
                 "largest factor, and few enough for the geometry to fit in memory")
      ->capture_default_str()
      ->check(CLI::Range(1, kMaxCells));
  app.add_option("--compositor", o.compositor, "direct-send | binary-swap | radix-k")
      ->capture_default_str()
      ->check(from_parser("COMPOSITOR", [](const std::string& v) { parse_compositor(v); }));
  app.add_option("--composite-transport", o.composite_transport,
                 "auto | messages | shared: how composites move pixels between ranks; auto "
                 "composites in place through node-shared memory when every rank is on one "
                 "node and the budget is unlimited, with messages otherwise")
      ->capture_default_str()
      ->check(from_parser("TRANSPORT", [](const std::string& v) { parse_composite_transport(v); }));
  app.add_option("--budget", o.budget, "memory budget per rank: 256MiB, 1GiB, ... or unlimited")
      ->capture_default_str()
      ->check(from_parser("BYTES", [](const std::string& v) { parse_bytes(v); }));
  app.add_option("--colour-map", o.colour_map,
                 "static images: the colour map of the scalar, " + colour_map_names())
      ->capture_default_str()
      ->check(from_parser("MAP", [](const std::string& v) { parse_colour_map(v); }));
  app.add_option("--scalar-range", o.scalar_range,
                 "static images: the scalar values at the colour map's ends, LO,HI; auto: the "
                 "scalar's least and greatest over the whole scene, the same in every image")
      ->capture_default_str()
      ->check(from_parser("auto|LO,HI", [](const std::string& v) { parse_scalar_range(v); }));
  app.add_option("--colour-by", o.colour_by,
                 "a mesh:PATH workload's scalar: the PLY file's vertex property of this name "
                 "(default: the vertices' height, z)");
  app.add_flag("--flat", o.flat,
               "static images in one base colour, shaded, instead of coloured by the scalar");
  app.add_option("--policy", o.policy, policy_names() + (allow_all ? ", or all" : ""))
      ->capture_default_str()
      ->check(policy_validator(allow_all));
}

CLI::Validator policy_validator(bool allow_all) {
  return from_parser("POLICY", [allow_all](const std::string& v) {
    if (allow_all && v == "all") return;
    try {
      find_policy(v);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(e.what()) + (allow_all ? ", or all" : ""));
    }
  });
}

Job to_job(const JobOptions& o) {
  Job job = job_from_factors({.workload = o.workload,
                              .camera = o.camera,
                              .images = o.images,
                              .type = o.type,
                              .resolution = o.resolution,
                              .cells = o.cells,
                              .compositor = o.compositor,
                              .budget = o.budget});
  job.compositor.transport = parse_composite_transport(o.composite_transport);
  if (!o.colour_by.empty()) {
    if (job.workload.kind != WorkloadKind::mesh)
      throw std::invalid_argument("--colour-by: only a mesh:PATH workload has vertex properties");
    job.workload.colour_by = o.colour_by;
  }
  job.colouring = {.by_scalar = !o.flat,
                   .map = parse_colour_map(o.colour_map),
                   .range = parse_scalar_range(o.scalar_range)};
  if (!o.costs.empty()) {
    try {
      job.measured = std::make_shared<MeasuredRun>(read_measured_run(o.costs, std::nullopt));
    } catch (const MeasuredRunError& e) {
      throw std::invalid_argument(std::string("--costs: ") + e.what());
    }
  }
  return job;
}

std::string cells_memory_problem(const Job& job, int ranks, std::uint64_t memory_per_rank) {
  // The largest block's bytes, and which rank holds it.
  auto largest = [&](int cells) {
    const Decomposition d(ranks, cells, job_domain());
    std::pair<std::uint64_t, int> most{0, 0};
    for (int r = 0; r < ranks; ++r) most = std::max(most, {workload_bytes(job.workload, d, r), r});
    return most;
  };
  const auto [bytes, rank] = largest(job.cells);
  if (bytes <= memory_per_rank) return {};
  // The most cells that fit: bytes grow with the cells.
  const int least = factor_ranks(ranks)[0];
  int lo = least - 1, hi = job.cells;  // largest(lo) fits or lo is below the range; hi does not
  while (hi - lo > 1) {
    const int mid = lo + (hi - lo) / 2;
    (largest(mid).first <= memory_per_rank ? lo : hi) = mid;
  }
  const std::string allowed = lo < least ? std::string("none fits; run fewer ranks per node")
                                         : fmt::format("allowed here: --cells {}..{}", least, lo);
  return fmt::format(
      "--cells: {} cells make the {} workload's largest block (rank {} of {}) about {} of "
      "geometry, more than the {} of memory per rank here (the node's memory over its ranks); {}",
      job.cells, to_string(job.workload), rank, ranks, format_bytes(bytes),
      format_bytes(memory_per_rank), allowed);
}

}  // namespace cinesched
