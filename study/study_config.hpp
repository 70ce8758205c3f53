#pragma once
/// @brief StudyConfig: the factor matrix of `cinesched study`, from JSON or built in.
///
/// A config is one or more phases; each phase is the cross product of its
/// factors (policies x workloads x cameras x image types x image counts x
/// resolutions x ranks x budgets). Settings and factors at the top level are
/// every phase's defaults. Example (a file for --config):
///   {"name": "mine", "cells": 64, "repeat": 2,
///    "phases": [{"name": "here", "ranks": [2], "workloads": ["imbalanced", "balanced"]},
///               {"name": "large", "ranks": "512..4096", "images": [40], "cells": 512}]}
/// Keys (all optional): name; phases; per phase or top level: policies,
/// workloads, cameras, image_types, images, resolutions, ranks (a list, where
/// 0 is the rank count the study is launched with, or `rank_counts_forms()`),
/// budgets, cells; top level only: repeat, threads,
/// write_images, compositor, network (a preset's name or an object of
/// network_from_json's fields), measure_resolution, ray_sample, synth_repeat,
/// render_cost_scale.
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "composite/composite_cost.hpp"
#include "runtime/comm.hpp"
#include "study/synth_trace.hpp"

namespace cinesched {

/// A bad config: the message names the field ("phases[1].cameras[0]") and
/// what is allowed there.
class StudyConfigError : public std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

struct StudyPhase {
  std::string name;
  std::vector<std::string> policies;  // traditional first: every speed-up's baseline
  std::vector<std::string> workloads, cameras, image_types;
  std::vector<int> images;
  std::vector<std::string> resolutions;  // WxH
  std::vector<int> ranks;                // 0: the rank count the study runs on
  std::vector<std::string> budgets;      // parse_bytes forms
  int cells = 64;                        // per axis of the whole domain
};

struct StudyConfig {
  std::string name;
  std::vector<StudyPhase> phases;
  int repeat = 2;             // measured cells: the last of `repeat` runs (steady state)
  int threads = 0;            // measured cells: worker threads per rank, 0 = cores / ranks
  bool write_images = false;  // measured cells: the paper timed rendering and compositing only
  std::string compositor = "direct-send";  // every cell's compositing schedule
  /// Simulated cells' network: a preset's name, a network_from_json object
  /// (a machine of the user's own), or null for kPaperMachineNetwork.
  nlohmann::json network;
  std::string measure_resolution;                  // synth-trace's reduced size, "" = the full size
  int ray_sample = SynthTraceConfig{}.ray_sample;  // synth-trace: one tile in this many traced
  int synth_repeat = 2;  // synth-trace: each render timed this often, fastest kept
  /// Simulated cells: every measured render cost times this. A sensitivity
  /// knob for a slower renderer than this machine's Embree, not a fit.
  double render_cost_scale = 1;
};

/// Every setting of `config`, as parse_study_config reads it back (a study's
/// DIR/config.json, which --resume compares and --config accepts).
nlohmann::ordered_json study_config_json(const StudyConfig& config);

/// The network a config's simulated cells run on.
NetworkModel study_network(const StudyConfig& config);

/// Reads a config; `origin` (a file name) prefixes every error. Throws StudyConfigError.
StudyConfig parse_study_config(const nlohmann::json& config, const std::string& origin);

/// "quick" (a few minutes on 2 cores: measured at 2 ranks, simulated at 8
/// and 64) or "paper" (the paper's 552 tests, simulated at 512-4096 ranks);
/// throws StudyConfigError for another name.
StudyConfig builtin_study_config(const std::string& name);
inline constexpr const char* kBuiltinStudyConfigs = "quick, paper";
bool is_builtin_study_config(const std::string& name);

/// A JSON file (a regular file of that name), else a built-in name; throws
/// StudyConfigError (also for a file that cannot be read or parsed, with
/// the byte of the syntax error, and for a directory of a name not built in).
StudyConfig load_study_config(const std::string& spec);

/// The same, collective: rank 0 alone reads `spec` and every rank gets its
/// config or its error, so that ranks that see the file system differently
/// (one started late, after `--out` made a directory of that name) agree.
StudyConfig load_study_config(const Comm& comm, const std::string& spec);

}  // namespace cinesched
