// synth_trace_check FILE IMAGES RANKS... [--expect-empty]: checks a `cinesched synth-trace`
// file against its schema (study/synth_trace_file.hpp) and the invariants a
// replay relies on; prints every violation and exits 1 if there is one.
// --expect-empty: some rank must have no triangles (and so cost 0).
// A C++ checker rather than a script: the CI machine may have no python.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace {

using Json = nlohmann::ordered_json;
int failures = 0;
int empty_ranks = 0;

void expect(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "synth_trace_check: %s\n", what.c_str());
    ++failures;
  }
}

std::vector<std::string> keys(const Json& object) {
  std::vector<std::string> out;
  for (const auto& item : object.items()) out.push_back(item.key());
  return out;
}

bool close(double a, double b) { return std::abs(a - b) <= 1e-9 + 1e-9 * std::abs(b); }

void check_rank_count(const Json& rc, int ranks, int images, std::int64_t pixels) {
  const std::string at = "ranks " + std::to_string(ranks) + ": ";
  expect(keys(rc) == std::vector<std::string>{"ranks", "per_rank", "render_sum_of_max_seconds",
                                              "render_max_of_sum_seconds", "ranks_with_geometry",
                                              "max_over_mean_triangles"},
         at + "keys differ from the schema");
  expect(rc["ranks"] == ranks, at + "\"ranks\" is " + rc["ranks"].dump());
  const Json& per_rank = rc["per_rank"];
  expect(per_rank.is_array() && int(per_rank.size()) == ranks,
         at + "per_rank has " + std::to_string(per_rank.size()) + " entries");
  std::vector<double> max_per_image(images, 0.0);
  double max_of_sum = 0;
  int with_geometry = 0, empty = 0;
  for (std::size_t p = 0; p < per_rank.size(); ++p) {
    const Json& r = per_rank[p];
    const std::string here = at + "rank " + std::to_string(p) + ": ";
    expect(keys(r) == std::vector<std::string>{"rank", "triangles", "render_costs", "active_pixels",
                                               "written_pixels", "written_first"},
           here + "keys differ from the schema");
    expect(r["rank"] == int(p), here + "\"rank\" is " + r["rank"].dump());
    const Json& costs = r["render_costs"];
    const Json& active = r["active_pixels"];
    const Json& written = r["written_pixels"];
    const Json& first = r["written_first"];
    if (!costs.is_array() || int(costs.size()) != images || !active.is_array() ||
        int(active.size()) != images || !written.is_array() || int(written.size()) != images ||
        !first.is_array() || int(first.size()) != images) {
      expect(false, here +
                        "render_costs, active_pixels, written_pixels and written_first must hold "
                        "one entry per image");
      continue;
    }
    const bool geometry = r["triangles"].get<std::uint64_t>() > 0;
    with_geometry += geometry;
    double sum = 0;
    for (int i = 0; i < images; ++i) {
      const double c = costs[i].get<double>();
      expect(costs[i].is_number() && std::isfinite(c) && c >= 0,
             here + "cost " + costs[i].dump() + " is not a finite non-negative number");
      expect(active[i].is_number_integer() && active[i].get<std::int64_t>() >= 0 &&
                 active[i].get<std::int64_t>() <= pixels,
             here + "active pixel count " + active[i].dump() + " outside [0, W*H]");
      expect(written[i].is_number_integer() && written[i].get<std::int64_t>() >= 0 &&
                 written[i].get<std::int64_t>() <= pixels,
             here + "written pixel count " + written[i].dump() + " outside [0, W*H]");
      expect(first[i].is_number_integer() && first[i].get<std::int64_t>() >= 0 &&
                 first[i].get<std::int64_t>() + written[i].get<std::int64_t>() <= pixels,
             here + "written span from " + first[i].dump() + " does not end within W*H");
      if (!geometry) {
        expect(c == 0 && active[i] == 0, here + "no triangles but a cost or active pixels");
      } else {
        expect(c > 0, here + "a rendered block with cost 0");
      }
      sum += c;
      max_per_image[i] = std::max(max_per_image[i], c);
    }
    empty += !geometry;
    empty_ranks += !geometry;
    max_of_sum = std::max(max_of_sum, sum);
  }
  double sum_of_max = 0;
  for (double m : max_per_image) sum_of_max += m;
  const double som = rc["render_sum_of_max_seconds"].get<double>();
  const double mos = rc["render_max_of_sum_seconds"].get<double>();
  expect(close(som, sum_of_max), at + "render_sum_of_max_seconds " + std::to_string(som) +
                                     " != recomputed " + std::to_string(sum_of_max));
  expect(close(mos, max_of_sum), at + "render_max_of_sum_seconds " + std::to_string(mos) +
                                     " != recomputed " + std::to_string(max_of_sum));
  expect(som >= mos, at + "sum of max < max of sum");
  expect(rc["ranks_with_geometry"] == with_geometry, at + "ranks_with_geometry is wrong");
  expect(rc["max_over_mean_triangles"].get<double>() >= (with_geometry > 0 ? 1.0 : 0.0),
         at + "max_over_mean_triangles below 1");
  std::printf("ranks %d: %d with geometry, %d without, sum of max %.6f s >= max of sum %.6f s\n",
              ranks, with_geometry, empty, som, mos);
}

}  // namespace

int main(int argc, char** argv) try {
  bool expect_empty = false;
  if (argc > 1 && std::string(argv[argc - 1]) == "--expect-empty") {
    expect_empty = true;
    --argc;
  }
  if (argc < 4) {
    std::fprintf(stderr, "usage: synth_trace_check FILE IMAGES RANKS... [--expect-empty]\n");
    return 2;
  }
  std::ifstream in(argv[1]);
  const Json t = Json::parse(in, nullptr, false);
  if (!t.is_object()) {
    std::fprintf(stderr, "synth_trace_check: %s is not a JSON object\n", argv[1]);
    return 1;
  }
  const int images = std::atoi(argv[2]);
  std::vector<int> ranks;
  for (int k = 3; k < argc; ++k) ranks.push_back(std::atoi(argv[k]));

  expect(keys(t) == std::vector<std::string>{"source",
                                             "format",
                                             "program",
                                             "workload",
                                             "camera",
                                             "images",
                                             "image_type",
                                             "width",
                                             "height",
                                             "resolution",
                                             "cells",
                                             "compositor",
                                             "measured_width",
                                             "measured_height",
                                             "scale",
                                             "ray_sample",
                                             "background_fill_seconds",
                                             "cost_unit",
                                             "rank_counts",
                                             "scaling_check"},
         "top-level keys differ from the schema: " + Json(keys(t)).dump());
  expect(t["source"] == "synth-trace" && t["format"] == 1 && t["program"] == "cinesched",
         "not a format-1 synth-trace of cinesched");
  expect(t["images"] == images, "\"images\" is " + t["images"].dump());
  expect(t["compositor"] == "direct-send" || t["compositor"] == "binary-swap" ||
             t["compositor"] == "radix-k",
         "compositor is not direct-send, binary-swap or radix-k: " + t["compositor"].dump());
  expect(t["image_type"] == "static" || t["image_type"] == "explorable", "bad image_type");
  const int w = t["width"], h = t["height"], mw = t["measured_width"], mh = t["measured_height"];
  expect(t["resolution"] == std::to_string(w) + "x" + std::to_string(h), "resolution != WxH");
  expect(close(t["scale"].get<double>(), double(w) * h / (double(mw) * mh)),
         "scale != (W*H)/(w*h)");
  const Json& sample = t["ray_sample"];
  expect(sample == 1 || sample == 2 || sample == 4 || sample == 8 || sample == 16,
         "ray_sample is not 1, 2, 4, 8 or 16: " + sample.dump());
  const Json& fill = t["background_fill_seconds"];
  expect(fill.is_number() && fill.get<double>() > 0, "background_fill_seconds is not > 0");
  expect(t["cost_unit"] == "single-thread seconds at the full resolution", "bad cost_unit");
  const Json& counts = t["rank_counts"];
  expect(counts.is_array() && counts.size() == ranks.size(), "rank_counts has the wrong length");
  for (std::size_t k = 0; k < std::min(counts.size(), ranks.size()); ++k) {
    check_rank_count(counts[k], ranks[k], images, std::int64_t(w) * h);
  }
  const Json& checks = t["scaling_check"];
  expect(checks.is_array() && !checks.empty(), "scaling_check is empty");
  for (const Json& s : checks) {
    expect(keys(s) == std::vector<std::string>{"rank", "image", "measured_full_seconds",
                                               "scaled_seconds", "ratio"},
           "scaling_check entry keys differ from the schema: " + s.dump());
    const double full = s["measured_full_seconds"], scaled = s["scaled_seconds"];
    expect(full > 0 && scaled > 0 && close(s["ratio"].get<double>(), full / scaled),
           "scaling_check entry inconsistent: " + s.dump());
    const int rank = s["rank"], image = s["image"];
    expect(rank >= 0 && rank < ranks.front() && image >= 0 && image < images &&
               close(scaled, counts[0]["per_rank"][rank]["render_costs"][image].get<double>()),
           "scaling_check entry does not match the first rank count's cost: " + s.dump());
  }
  if (expect_empty) expect(empty_ranks > 0, "no rank without triangles, though one was expected");
  if (failures == 0) std::printf("synth_trace_check: %s matches the schema\n", argv[1]);
  return failures == 0 ? 0 : 1;
} catch (const std::exception& e) {
  // A missing key or a value of the wrong type.
  std::fprintf(stderr, "synth_trace_check: %s\n", e.what());
  return 1;
}
