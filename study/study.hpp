#pragma once
/// @brief The study: a StudyConfig's cells, run for real at the rank count the
/// study runs on and simulated (replay on synth-trace costs) at every other.
///
/// Output directory (every file listed as this program's, tasks/database_directory.hpp):
///   config.json               the config as resolved (--resume checks it)
///   results.csv, results.json one row per cell (a policy on a configuration), rewritten
///                             atomically after each configuration: a killed study
///                             loses at most the configuration in flight
///   runs/<configuration>/<policy>.cdb/run.json   measured cells
///   costs/<...>.json          synth-trace files of the simulated cells (reused by --resume,
///                             and by other studies with --reuse-costs)
///   figure3/<workload>-<camera>.csv   the paper's Figure 3 input (see render_profile_csv),
///                             and .json beside it: its phase, mode, ranks, images, resolution
/// Tables and plots are made from results.csv (study/study_tables.hpp).
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runtime/comm.hpp"
#include "session/run_job.hpp"
#include "study/study_config.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/job.hpp"

namespace cinesched {

/// One row of results.csv.
struct StudyRow {
  std::string phase, mode, policy, paper_algorithm;  // mode: measured | simulated
  std::string workload, camera, image_type;
  int images = 0;
  std::string resolution;
  int ranks = 0;
  std::string budget;
  int cells = 0;
  int batch_size = 0;
  double total_seconds = 0, render_seconds = 0, composite_seconds = 0, gather_seconds = 0,
         write_seconds = 0;
  double render_sum_of_max_seconds = 0;  // sum_i max_p R(p,i): A1's render time (eq. 1)
  double render_max_of_sum_seconds = 0;  // max_p sum_i R(p,i): A2-A4's (eqs. 2-4)
  double speedup_over_traditional = 0;
  double max_over_mean_triangles = 0;
  double share_of_ranks_with_geometry = 0;
  double peak_reserved_bytes = 0;
  std::string network;  // simulated: the network model; measured: "measured"

  /// Its factors: what --resume matches.
  std::string key() const;
};

/// A row as results.json holds it (docs/schema/results.schema.json).
nlohmann::ordered_json study_row_json(const StudyRow& row);

/// results.csv's header line (no newline) and rows.
std::string study_csv_header();
std::string study_csv_line(const StudyRow& row);
/// Reads a results.csv; throws std::invalid_argument naming the line.
std::vector<StudyRow> read_study_csv(const std::string& text, const std::string& origin);

/// A configuration: one phase's factors except the policy; its cells share
/// traditional's run as the baseline of their speed-ups.
struct StudyConfiguration {
  const StudyPhase* phase = nullptr;
  std::string workload, camera, image_type;
  int images = 0;
  std::string resolution;
  int ranks = 0;  // resolved: never 0
  std::string budget;
  bool measured = false;     // at the rank count the study runs on
  std::string name() const;  // file-name safe
};

/// Every configuration of `config`, phases in order, `launched_ranks`
/// standing for 0; measured ones first within each phase.
std::vector<StudyConfiguration> study_configurations(const StudyConfig& config, int launched_ranks);

/// The Job of configuration `c` (no output path).
Job study_job(const StudyConfiguration& c, const StudyConfig& config);

/// Why the study's input is bad, naming the field, or "" (collective, the
/// same on every rank): every mesh file (read on every rank, as the
/// measured runs read it), every plan's size, and every plan a budget or
/// this node's memory could refuse: the measured configurations' and those
/// under a budget, each made once. Run before anything is written.
std::string study_input_problem(const Comm& comm, const StudyConfig& config);

/// Why `config` cannot run on `launched_ranks` ranks, naming the field, or
/// "": the cells of phases at the launched rank count, a measure_resolution
/// that is not a reduced size of every resolution.
std::string study_config_problem(const StudyConfig& config, int launched_ranks);

struct StudyOptions {
  std::filesystem::path out;
  bool resume = false;
  /// Another study's directory whose costs/ files (synth-trace, of the same
  /// job, rank counts and measured size) are used instead of measuring.
  std::filesystem::path reuse_costs;
  /// Maps each measured run's image memory in its setup (RunOptions::touch_memory).
  TouchMemory touch_memory;
};

/// Why the study cannot write `options.out` (collective; "" if it can): it
/// must be absent, empty, or a study directory, and with results there only
/// with --resume and the same config.
std::string study_out_problem(const Comm& comm, const StudyConfig& config,
                              const StudyOptions& options);

/// study_out_problem, then rank 0 takes the OutputLock of `options.out`
/// (collective): the lock on rank 0, null elsewhere. Throws
/// cinesched::Error (bad_input, rank 0, the problem as its message) on
/// every rank.
std::unique_ptr<OutputLock> claim_study_out(const Comm& comm, const StudyConfig& config,
                                            const StudyOptions& options);

/// What run_study reports before and after each configuration (rank 0).
struct StudyProgress {
  std::size_t done = 0, total = 0, skipped = 0;
  const StudyConfiguration* current = nullptr;  // null when all are done
  std::string activity;                         // what the current one is doing, when it takes long
  double elapsed_seconds = 0, left_seconds = 0;
};

/// Runs every configuration not already in results.csv (collective: the
/// measured ones on every rank together, the simulated ones on rank 0 while
/// the others wait without spinning). Returns every row on rank 0 (those
/// kept from earlier runs too), none elsewhere. Throws cinesched::Error on
/// every rank together: a measured run's, or for a simulated configuration
/// (run on rank 0) rank 0's, with no task and a message that names the
/// configuration. results.csv keeps every configuration that ended.
std::vector<StudyRow> run_study(const Comm& comm, const StudyConfig& config,
                                const StudyOptions& options,
                                const std::function<void(const StudyProgress&)>& progress);

}  // namespace cinesched
