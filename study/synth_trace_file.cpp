#include "study/synth_trace_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <system_error>

#include "runtime/atomic_file.hpp"

namespace cinesched {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::ordered_json;

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

std::string errno_text() { return std::strerror(errno); }

Json rank_json(int rank, const RankCosts& r) {
  return Json{{"rank", rank},
              {"triangles", r.triangles},
              {"render_costs", r.render_costs},
              {"active_pixels", r.active_pixels},
              {"written_pixels", r.written_pixels},
              {"written_first", r.written_first}};
}

}  // namespace

std::string synth_trace_json(const SynthTrace& t) {
  const SynthTraceConfig& c = t.config;
  Json head{{"source", kSynthTraceSource},
            {"format", kSynthTraceFormat},
            {"program", "cinesched"},
            {"workload", to_string(c.workload)},
            {"camera", std::string(to_string(c.camera))},
            {"images", c.images},
            {"image_type", std::string(to_string(c.type))},
            {"width", c.width},
            {"height", c.height},
            {"resolution", std::to_string(c.width) + "x" + std::to_string(c.height)},
            {"cells", c.cells},
            {"compositor", std::string(to_string(c.compositor.algorithm))},
            {"measured_width", c.measured_width},
            {"measured_height", c.measured_height},
            {"scale", t.scale},
            {"ray_sample", c.ray_sample},
            {"background_fill_seconds", t.background_fill},
            {"cost_unit", kSynthTraceCostUnit}};
  // Written by hand around nlohmann's values: one line per rank instead of
  // one per number (dump(2)) or one line of tens of megabytes (dump()).
  std::string out = "{\n";
  for (const auto& [key, value] : head.items()) {
    out += "  " + Json(key).dump() + ": " + value.dump() + ",\n";
  }
  out += "  \"rank_counts\": [";
  for (std::size_t k = 0; k < t.rank_counts.size(); ++k) {
    const RankCountTrace& rc = t.rank_counts[k];
    out += k == 0 ? "\n" : ",\n";
    out += "    {\"ranks\": " + std::to_string(rc.ranks) + ",\n     \"per_rank\": [\n";
    for (std::size_t p = 0; p < rc.per_rank.size(); ++p) {
      out += "      " + rank_json(int(p), rc.per_rank[p]).dump();
      out += p + 1 < rc.per_rank.size() ? ",\n" : "\n";
    }
    out += "     ],\n";
    out += "     \"render_sum_of_max_seconds\": " + Json(rc.sum_of_max()).dump() + ",\n";
    out += "     \"render_max_of_sum_seconds\": " + Json(rc.max_of_sum()).dump() + ",\n";
    out += "     \"ranks_with_geometry\": " + Json(rc.ranks_with_geometry()).dump() + ",\n";
    out += "     \"max_over_mean_triangles\": " + Json(rc.max_over_mean_triangles()).dump() + "}";
  }
  out += "\n  ],\n  \"scaling_check\": [";
  for (std::size_t k = 0; k < t.scaling_check.size(); ++k) {
    const ScalingCheck& s = t.scaling_check[k];
    out += k == 0 ? "\n    " : ",\n    ";
    out += Json{{"rank", s.rank},
                {"image", s.image},
                {"measured_full_seconds", s.measured_full_seconds},
                {"scaled_seconds", s.scaled_seconds},
                {"ratio", s.ratio()}}
               .dump();
  }
  out += t.scaling_check.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return out;
}

std::string synth_trace_out_problem(const fs::path& out) {
  std::error_code ec;
  const fs::path dir = fs::absolute(out, ec).parent_path();
  if (out.empty() || out.filename().empty() || out.filename() == "." || out.filename() == "..") {
    return quoted(out) + " does not name a file";
  }
  if (!fs::is_directory(dir, ec)) return "directory " + quoted(dir) + " does not exist";
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    return "cannot write in directory " + quoted(dir) + ": " + errno_text();
  }
  const fs::file_status status = fs::symlink_status(out, ec);
  if (!fs::exists(status)) return {};
  if (fs::is_symlink(status)) return quoted(out) + " is a symbolic link; refusing to replace it";
  if (fs::is_directory(status)) return quoted(out) + " is a directory; name a file";
  const std::string refuse =
      quoted(out) + " exists and is not a synth-trace file written by cinesched";
  if (!fs::is_regular_file(status)) return refuse + "; refusing to overwrite it";
  std::ifstream in(out);
  const Json existing = Json::parse(in, nullptr, /*allow_exceptions=*/false);
  auto is = [&](const char* key, const char* want) {
    return existing.is_object() && existing.contains(key) && existing[key].is_string() &&
           existing[key].get<std::string>() == want;
  };
  if (!is("source", kSynthTraceSource) || !is("program", "cinesched")) {
    return refuse + " (no \"source\": \"synth-trace\"); refusing to overwrite it";
  }
  return {};
}

void write_synth_trace(const fs::path& out, const std::string& text) {
  // Nothing locks `out`: each writer its own temporary, and `out` checked
  // again just before the rename, as someone may have put a file there
  // while we measured.
  write_file_atomically(
      fs::absolute(out), text,
      {.sync = Sync::contents_and_name, .unique_temporary = true, .before_rename = [&] {
         if (std::string why = synth_trace_out_problem(out); !why.empty())
           throw std::runtime_error(why);
       }});
}

}  // namespace cinesched
