#include "study/study_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "composite/composite_cost.hpp"
#include "composite/compositor.hpp"
#include "policies/policy.hpp"
#include "render/camera.hpp"
#include "render/workload.hpp"
#include "runtime/memory_budget.hpp"
#include "study/rank_counts.hpp"
#include "study/replay.hpp"
#include "tasks/input_file.hpp"
#include "tasks/job.hpp"

namespace cinesched {
namespace {

constexpr const char* kFactorKeys[] = {"policies",    "workloads", "cameras",
                                       "image_types", "images",    "resolutions",
                                       "ranks",       "budgets",   "cells"};
constexpr const char* kTopKeys[] = {
    "name",         "phases",       "repeat",           "threads",
    "write_images", "compositor",   "network",          "measure_resolution",
    "ray_sample",   "synth_repeat", "render_cost_scale"};

class Reader {
 public:
  explicit Reader(std::string origin) : origin_(std::move(origin)) {}

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw StudyConfigError(fmt::format("{}: {}: {}", origin_, where, what));
  }

  void only_keys(const nlohmann::json& object, const std::string& where, bool top) const {
    if (!object.is_object()) fail(where.empty() ? "config" : where, "expected a JSON object");
    std::set<std::string> allowed(std::begin(kFactorKeys), std::end(kFactorKeys));
    if (top)
      allowed.insert(std::begin(kTopKeys), std::end(kTopKeys));
    else
      allowed.insert("name");
    for (const auto& [key, value] : object.items()) {
      if (allowed.contains(key)) continue;
      std::string list;
      for (const std::string& k : allowed) list += (list.empty() ? "" : ", ") + k;
      fail(at(where, key), "unknown key (allowed: " + list + ")");
    }
  }

  std::string string(const nlohmann::json& v, const std::string& where) const {
    if (!v.is_string()) fail(where, "expected a string");
    return v.get<std::string>();
  }

  int integer(const nlohmann::json& v, const std::string& where, int low, int high) const {
    if (!v.is_number_integer()) fail(where, "expected an integer");
    const auto n = v.get<std::int64_t>();
    if (n < low || n > high) fail(where, fmt::format("{} is outside {}..{}", n, low, high));
    return int(n);
  }

  // A string that `check` accepts (it throws std::invalid_argument naming
  // the allowed values).
  template <class Check>
  std::string checked(const nlohmann::json& v, const std::string& where, Check check) const {
    std::string s = string(v, where);
    try {
      check(s);
    } catch (const std::invalid_argument& e) {
      fail(where, e.what());
    }
    return s;
  }

  // A non-empty list of strings, each checked by `check` (which throws
  // std::invalid_argument with the allowed values), no value twice.
  template <class Check>
  std::vector<std::string> strings(const nlohmann::json& v, const std::string& where,
                                   Check check) const {
    if (!v.is_array() || v.empty()) fail(where, "expected a non-empty list");
    std::vector<std::string> out;
    for (std::size_t k = 0; k < v.size(); ++k) {
      const std::string item = at(where, k);
      std::string s = checked(v[k], item, check);
      if (std::find(out.begin(), out.end(), s) != out.end())
        fail(item, "'" + s + "' is listed twice");
      out.push_back(std::move(s));
    }
    return out;
  }

  static std::string at(const std::string& where, const std::string& key) {
    return where.empty() ? key : where + "." + key;
  }
  static std::string at(const std::string& where, std::size_t k) {
    return fmt::format("{}[{}]", where, k);
  }

 private:
  std::string origin_;
};

void check_resolution(const std::string& s) {
  int w = 0, h = 0;
  if (!parse_resolution(s, w, h)) {
    throw std::invalid_argument(
        fmt::format("'{}' is not WxH with each side in 1..{}", s, kMaxImageSide));
  }
}

void read_factors(const Reader& in, const nlohmann::json& o, const std::string& where,
                  StudyPhase& phase) {
  auto has = [&](const char* key) { return o.contains(key); };
  auto path = [&](const char* key) { return Reader::at(where, key); };
  if (has("policies")) {
    phase.policies =
        in.strings(o["policies"], path("policies"), [](const std::string& s) { find_policy(s); });
    if (phase.policies.front() != "traditional") {
      auto it = std::find(phase.policies.begin(), phase.policies.end(), "traditional");
      if (it == phase.policies.end()) {
        in.fail(path("policies"),
                "must list traditional, the baseline of every speed-up (allowed: " +
                    policy_names() + ")");
      }
      std::rotate(phase.policies.begin(), it, it + 1);
    }
  }
  if (has("workloads")) {
    phase.workloads = in.strings(o["workloads"], path("workloads"), [](const std::string& s) {
      if (s.find(',') != std::string::npos) {
        throw std::invalid_argument("a study's workload may not contain ','");
      }
      parse_workload(s);
    });
  }
  if (has("cameras")) {
    phase.cameras = in.strings(o["cameras"], path("cameras"),
                               [](const std::string& s) { parse_camera_set(s); });
  }
  if (has("image_types")) {
    phase.image_types = in.strings(o["image_types"], path("image_types"), [](const std::string& s) {
      if (s != "static" && s != "explorable") {
        throw std::invalid_argument("'" + s +
                                    "' is not an image type (allowed: static, explorable)");
      }
    });
  }
  if (has("images")) {
    const nlohmann::json& v = o["images"];
    if (!v.is_array() || v.empty()) in.fail(path("images"), "expected a non-empty list");
    phase.images.clear();
    for (std::size_t k = 0; k < v.size(); ++k) {
      phase.images.push_back(in.integer(v[k], Reader::at(path("images"), k), 1, 100000));
    }
  }
  if (has("resolutions")) {
    phase.resolutions = in.strings(o["resolutions"], path("resolutions"), check_resolution);
  }
  if (has("ranks")) {
    const nlohmann::json& v = o["ranks"];
    phase.ranks.clear();
    if (v.is_string()) {
      try {
        phase.ranks = parse_rank_counts(v.get<std::string>());
      } catch (const std::invalid_argument& e) {
        in.fail(path("ranks"), e.what());
      }
    } else {
      if (!v.is_array() || v.empty()) {
        in.fail(path("ranks"),
                "expected a non-empty list of rank counts, or " + rank_counts_forms());
      }
      for (std::size_t k = 0; k < v.size(); ++k) {
        // 0: the rank count the study is launched with (the default).
        const int r = in.integer(v[k], Reader::at(path("ranks"), k), 0, kMaxRankCount);
        if (std::find(phase.ranks.begin(), phase.ranks.end(), r) != phase.ranks.end()) {
          in.fail(Reader::at(path("ranks"), k), fmt::format("rank count {} is listed twice", r));
        }
        phase.ranks.push_back(r);
      }
    }
  }
  if (has("budgets")) {
    phase.budgets =
        in.strings(o["budgets"], path("budgets"), [](const std::string& s) { parse_bytes(s); });
  }
  if (has("cells")) phase.cells = in.integer(o["cells"], path("cells"), 1, kMaxCells);
}

}  // namespace

StudyConfig parse_study_config(const nlohmann::json& config, const std::string& origin) {
  const Reader in(origin);
  in.only_keys(config, "", true);
  StudyConfig c;
  c.name = config.contains("name") ? in.string(config["name"], "name") : "study";
  if (config.contains("repeat")) c.repeat = in.integer(config["repeat"], "repeat", 1, 100);
  if (config.contains("threads")) c.threads = in.integer(config["threads"], "threads", 0, 1024);
  if (config.contains("write_images")) {
    if (!config["write_images"].is_boolean()) in.fail("write_images", "expected true or false");
    c.write_images = config["write_images"].get<bool>();
  }
  if (config.contains("compositor")) {
    c.compositor = in.checked(config["compositor"], "compositor",
                              [](const std::string& v) { parse_compositor(v); });
  }
  if (config.contains("network")) {
    const nlohmann::json& v = config["network"];
    if (v.is_string()) {
      // "" is the default, as config.json records it.
      in.checked(v, "network", [](const std::string& name) {
        if (!name.empty()) network_preset(name);
      });
    } else if (v.is_object()) {
      try {
        network_from_json(v);
      } catch (const std::invalid_argument& e) {
        const std::string what = e.what();  // "network: ...", named once here
        in.fail("network", what.starts_with("network: ") ? what.substr(9) : what);
      }
    } else {
      in.fail("network", "expected a preset (" + network_preset_names() +
                             ") or an object of the network model's fields");
    }
    c.network = v;
  }
  if (config.contains("measure_resolution")) {
    // "" is the full size, as config.json records it.
    c.measure_resolution =
        in.checked(config["measure_resolution"], "measure_resolution", [](const std::string& v) {
          if (!v.empty()) check_resolution(v);
        });
  }
  if (config.contains("render_cost_scale")) {
    const nlohmann::json& v = config["render_cost_scale"];
    if (!v.is_number() || !(v.get<double>() > 0) || !std::isfinite(v.get<double>())) {
      in.fail("render_cost_scale", "expected a number > 0");
    }
    c.render_cost_scale = v.get<double>();
  }
  if (config.contains("ray_sample")) {
    const nlohmann::json& v = config["ray_sample"];
    if (!v.is_number_integer() || (v != 1 && v != 2 && v != 4 && v != 8 && v != 16)) {
      in.fail("ray_sample", "expected 1, 2, 4, 8 or 16");
    }
    c.ray_sample = v.get<int>();
  }
  if (config.contains("synth_repeat")) {
    c.synth_repeat = in.integer(config["synth_repeat"], "synth_repeat", 1, 100);
  }
  // Every phase starts from the top level's factors.
  StudyPhase defaults{
      .name = "main",
      .policies = {"traditional", "render-then-composite", "multi-composite", "no-gather"},
      .workloads = {"imbalanced"},
      .cameras = {"cinema"},
      .image_types = {"static"},
      .images = {20},
      .resolutions = {"256x256"},
      .ranks = {0},
      .budgets = {"unlimited"}};
  read_factors(in, config, "", defaults);
  if (!config.contains("phases")) {
    c.phases.push_back(defaults);
  } else {
    const nlohmann::json& phases = config["phases"];
    if (!phases.is_array() || phases.empty()) in.fail("phases", "expected a non-empty list");
    for (std::size_t k = 0; k < phases.size(); ++k) {
      const std::string where = Reader::at("phases", k);
      in.only_keys(phases[k], where, false);
      StudyPhase phase = defaults;
      phase.name = phases[k].contains("name") ? in.string(phases[k]["name"], where + ".name")
                                              : fmt::format("phase{}", k + 1);
      if (phase.name.empty() || phase.name.find_first_of(",/\\\"") != std::string::npos) {
        in.fail(where + ".name", "'" + phase.name + "' must be non-empty, without , / \\ or \"");
      }
      for (const StudyPhase& other : c.phases) {
        if (other.name == phase.name)
          in.fail(where + ".name", "'" + phase.name + "' is used twice");
      }
      read_factors(in, phases[k], where, phase);
      c.phases.push_back(std::move(phase));
    }
  }
  // Every block of every rank count needs a cell per axis.
  for (std::size_t k = 0; k < c.phases.size(); ++k) {
    for (int r : c.phases[k].ranks) {
      if (r == 0) continue;
      if (std::string why = cells_problem(c.phases[k].cells, r); !why.empty()) {
        in.fail(config.contains("phases") ? Reader::at("phases", k) + ".cells" : "cells", why);
      }
    }
  }
  return c;
}

bool is_builtin_study_config(const std::string& name) { return name == "quick" || name == "paper"; }

StudyConfig builtin_study_config(const std::string& name) {
  const std::vector<std::string> paper_algorithms = {"traditional", "render-then-composite",
                                                     "multi-composite", "no-gather"};
  nlohmann::json c;
  if (name == "quick") {
    // The paper's matrix in small: every policy measured on this machine's
    // rank count; the paper's algorithms simulated at 64 ranks on costs
    // measured here, and from 8 to 64 ranks for Table 2.
    c = {{"name", "quick"},
         {"cells", 64},
         {"image_types", {"static", "explorable"}},
         {"phases",
          {{{"name", "measured"},
            {"policies",
             {"traditional", "render-then-composite", "multi-composite", "no-gather", "pipelined",
              "adaptive"}},
            {"workloads", {"balanced", "imbalanced", "slice", "isosurface"}},
            {"cameras", {"cinema", "inverse-cinema"}},
            {"images", {20, 40}},
            {"resolutions", {"256x256"}}},
           {{"name", "simulated"},
            {"policies", paper_algorithms},
            {"workloads", {"balanced", "imbalanced", "slice", "isosurface"}},
            {"cameras", {"cinema", "inverse-cinema", "surface"}},
            {"images", {40}},
            {"resolutions", {"512x512"}},
            {"ranks", {64}}},
           {{"name", "scaling"},
            {"policies", paper_algorithms},
            {"workloads", {"balanced"}},
            {"cameras", {"cinema"}},
            {"images", {40}},
            {"resolutions", {"512x512"}},
            {"ranks", "8..64"}}}}};
  } else if (name == "paper") {
    // Section 4.2: phase 1 is 4 algorithms x 2 image types x 4 workloads x
    // 3 cameras x 5 image counts at 512 ranks (480 tests); phase 2 holds
    // 40 images, balanced, cinema and varies the ranks over the 9 cubes
    // 512..4096 (72 tests). 1024^2 throughout.
    // IceT composited, whose automatic strategy is radix-k.
    c = {{"name", "paper"},
         {"cells", 512},
         {"compositor", "radix-k"},
         {"policies", paper_algorithms},
         {"resolutions", {"1024x1024"}},
         {"image_types", {"static", "explorable"}},
         {"phases",
          {{{"name", "phase1"},
            {"workloads", {"balanced", "imbalanced", "slice", "isosurface"}},
            {"cameras", {"cinema", "inverse-cinema", "surface"}},
            {"images", {20, 40, 60, 80, 100}},
            {"ranks", {512}}},
           {{"name", "phase2"},
            {"workloads", {"balanced"}},
            {"cameras", {"cinema"}},
            {"images", {40}},
            {"ranks", "512..4096"}}}}};
  } else {
    throw StudyConfigError(fmt::format(
        "--config: '{}' is neither a file nor a built-in config ({})", name, kBuiltinStudyConfigs));
  }
  return parse_study_config(c, "built-in config '" + name + "'");
}

StudyConfig load_study_config(const std::string& spec) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // A regular file is a config; otherwise a built-in's name wins over
  // whatever else has that name (a directory `quick` left by `--out quick`).
  if (!fs::is_regular_file(spec, ec)) {
    if (!fs::exists(spec, ec) || is_builtin_study_config(spec)) return builtin_study_config(spec);
    throw StudyConfigError(fmt::format(
        "--config: '{}' is not a regular file (a directory?) nor a built-in config ({})", spec,
        kBuiltinStudyConfigs));
  }
  nlohmann::json config;
  try {
    config = parse_json_input(read_input_file(spec, kMaxConfigFileBytes), spec);
  } catch (const InputFileError& e) {
    throw StudyConfigError(std::string("--config: ") + e.what());
  } catch (const nlohmann::json::parse_error& e) {
    throw StudyConfigError(fmt::format("{}: byte {}: not JSON ({})", spec, e.byte, e.what()));
  } catch (const nlohmann::json::exception& e) {  // a number beyond a double (1e400)
    throw StudyConfigError(fmt::format("{}: not JSON ({})", spec, e.what()));
  }
  return parse_study_config(config, spec);
}

StudyConfig load_study_config(const Comm& comm, const std::string& spec) {
  // Rank 0 alone looks at the file system; the others get its answer, so
  // that a file seen differently by a late rank cannot split them.
  std::string resolved, why;
  if (comm.rank() == 0) {
    try {
      resolved = study_config_json(load_study_config(spec)).dump();
    } catch (const StudyConfigError& e) {
      why = e.what();
    }
  }
  why = broadcast_string(comm, why);
  if (!why.empty()) throw StudyConfigError(why);
  resolved = broadcast_string(comm, resolved);
  return parse_study_config(nlohmann::json::parse(resolved), spec);
}

NetworkModel study_network(const StudyConfig& config) {
  if (config.network.is_object()) return network_from_json(config.network);
  const std::string name = config.network.is_string() ? config.network.get<std::string>() : "";
  return network_preset(name.empty() ? kPaperMachineNetwork : name);
}

nlohmann::ordered_json study_config_json(const StudyConfig& c) {
  nlohmann::ordered_json j;
  j["name"] = c.name;
  j["repeat"] = c.repeat;
  j["threads"] = c.threads;
  j["write_images"] = c.write_images;
  j["compositor"] = c.compositor;
  j["network"] = c.network.is_null() ? nlohmann::json("") : c.network;
  j["measure_resolution"] = c.measure_resolution;
  j["ray_sample"] = c.ray_sample;
  j["synth_repeat"] = c.synth_repeat;
  j["render_cost_scale"] = c.render_cost_scale;
  for (const StudyPhase& p : c.phases) {
    j["phases"].push_back({{"name", p.name},
                           {"policies", p.policies},
                           {"workloads", p.workloads},
                           {"cameras", p.cameras},
                           {"image_types", p.image_types},
                           {"images", p.images},
                           {"resolutions", p.resolutions},
                           {"ranks", p.ranks},
                           {"budgets", p.budgets},
                           {"cells", p.cells}});
  }
  return j;
}

}  // namespace cinesched
