#include "study/study.hpp"

#include <fmt/format.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "composite/composite_cost.hpp"
#include "policies/policy.hpp"
#include "policies/prediction.hpp"
#include "runtime/error.hpp"
#include "study/policy_run.hpp"
#include "study/synth_trace.hpp"
#include "study/synth_trace_file.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/job.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/output_paths.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr const char* kColumns[] = {"phase",
                                    "mode",
                                    "policy",
                                    "paper_algorithm",
                                    "workload",
                                    "camera",
                                    "image_type",
                                    "images",
                                    "resolution",
                                    "ranks",
                                    "budget",
                                    "cells",
                                    "batch_size",
                                    "total_seconds",
                                    "render_seconds",
                                    "composite_seconds",
                                    "gather_seconds",
                                    "write_seconds",
                                    "render_sum_of_max_seconds",
                                    "render_max_of_sum_seconds",
                                    "speedup_over_traditional",
                                    "max_over_mean_triangles",
                                    "share_of_ranks_with_geometry",
                                    "peak_reserved_bytes",
                                    "network"};
constexpr std::size_t kColumnCount = std::size(kColumns);

std::vector<std::string> split(const std::string& line, char by) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(line);
  while (std::getline(in, item, by)) out.push_back(item);
  if (!line.empty() && line.back() == by) out.emplace_back();
  return out;
}

// The whole of a file the study reads back (results.csv, a cost file).
std::string file_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// A row of `policy` on `c` with its factors only.
StudyRow factors_of(const StudyConfiguration& c, const std::string& policy) {
  return {.phase = c.phase->name,
          .policy = policy,
          .workload = c.workload,
          .camera = c.camera,
          .image_type = c.image_type,
          .images = c.images,
          .resolution = c.resolution,
          .ranks = c.ranks,
          .budget = c.budget,
          .cells = c.phase->cells};
}

// The rows of one configuration, from the summaries of its policies
// (traditional's first): the factors, the timings and the speed-ups.
std::vector<StudyRow> rows_of(const StudyConfiguration& c, const std::string& mode,
                              const std::vector<nlohmann::ordered_json>& summaries,
                              const MeasuredRun& costs, const nlohmann::json& per_rank,
                              const std::string& network) {
  // The geometry's balance: max/mean triangles and the share of ranks with any.
  double most = 0, sum = 0, with = 0;
  for (const auto& r : per_rank) {
    const double t = r.value("triangles", 0.0);
    most = std::max(most, t);
    sum += t;
    with += t > 0 ? 1 : 0;
  }
  const double n = double(per_rank.size());
  const double base = summaries.front()["total_seconds"].get<double>();
  std::vector<StudyRow> rows;
  for (const auto& s : summaries) {
    StudyRow r = factors_of(c, s["policy"].get<std::string>());
    r.mode = mode;
    r.paper_algorithm = s.value("paper_algorithm", std::string());
    r.batch_size = s.value("batch_size", 0);
    r.total_seconds = s["total_seconds"].get<double>();
    r.render_seconds = s.value("render_seconds", 0.0);
    r.composite_seconds = s.value("composite_seconds", 0.0);
    r.gather_seconds = s.value("gather_seconds", 0.0);
    r.write_seconds = s.value("write_seconds", 0.0);
    r.render_sum_of_max_seconds = render_sum_of_max(costs);
    r.render_max_of_sum_seconds = render_max_of_sum(costs);
    r.speedup_over_traditional = r.total_seconds > 0 ? base / r.total_seconds : 0;
    r.max_over_mean_triangles = sum > 0 ? most / (sum / n) : 0;
    r.share_of_ranks_with_geometry = n > 0 ? with / n : 0;
    r.peak_reserved_bytes = s.value("peak_reserved_bytes", 0.0);
    r.network = network;
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace

Job study_job(const StudyConfiguration& c, const StudyConfig& config) {
  return job_from_factors({.workload = c.workload,
                           .camera = c.camera,
                           .images = c.images,
                           .type = c.image_type,
                           .resolution = c.resolution,
                           .cells = c.phase->cells,
                           .compositor = config.compositor,
                           .budget = c.budget});
}

namespace {

// The synth-trace file a simulated configuration's costs come from: one per
// job but the rank count, holding every rank count the config simulates.
std::string synth_key(const StudyConfiguration& c) {
  return fmt::format("{}-{}-{}-{}-{}-c{}", c.workload, c.camera, c.image_type, c.resolution,
                     c.images, c.phase->cells);
}

std::string file_safe(std::string s) {
  for (char& ch : s) {
    if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-' && ch != '.' && ch != '_')
      ch = '_';
  }
  return s;
}

// Waits at a barrier without spinning: a waiting MPI rank would otherwise
// take the core the working one needs.
void quiet_barrier(const Comm& comm) {
  MPI_Request request;
  check_mpi(MPI_Ibarrier(comm.handle(), &request), "MPI_Ibarrier");
  for (int done = 0;;) {
    check_mpi(MPI_Test(&request, &done, MPI_STATUS_IGNORE), "MPI_Test");
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

class Study {
 public:
  Study(const Comm& comm, const StudyConfig& config, const StudyOptions& options,
        const std::function<void(const StudyProgress&)>& progress)
      : comm_(comm), config_(config), options_(options), progress_(progress) {}

  std::vector<StudyRow> run() {
    const std::vector<StudyConfiguration> all = study_configurations(config_, comm_.size());
    // Every rank learns what is done from rank 0's results.csv.
    std::string kept;
    // Rank 0's file work: a failure there must end every rank, not leave
    // them waiting in the runs.
    all_or_none(comm_, "preparing the study directory", [&] {
      if (comm_.rank() != 0) return;
      fs::create_directories(options_.out);
      const fs::path results = options_.out / "results.csv";
      if (options_.resume && fs::exists(results)) kept = file_text(results);
      write_owned_file(options_.out / "config.json", study_config_json(config_).dump(2) + "\n");
    });
    kept = broadcast_string(comm_, kept);
    // The same text on every rank, read alike: agreed all the same, so
    // that only an Error leaves run().
    all_or_none(comm_, "reading results.csv", [&] {
      if (!kept.empty()) rows_ = read_study_csv(kept, (options_.out / "results.csv").string());
    });
    std::set<std::string> done;
    for (const StudyRow& r : rows_) done.insert(r.key());
    std::vector<const StudyConfiguration*> pending;
    for (const StudyConfiguration& c : all) {
      bool complete = true;
      for (const std::string& p : c.phase->policies) complete &= done.contains(key_of(c, p));
      if (complete)
        ++skipped_;
      else
        pending.push_back(&c);
    }
    total_ = all.size();
    pending_ = pending;
    started_ = Clock::now();
    for (const StudyConfiguration* c : pending) {
      if (c->measured) run_measured(*c);
    }
    // Simulated configurations: rank 0 alone; the others wait without spinning.
    std::string failure;
    if (comm_.rank() == 0) {
      try {
        for (const StudyConfiguration* c : pending) {
          if (!c->measured) run_simulated(*c);
        }
      } catch (const std::exception& e) {
        failure = e.what();
      }
    }
    if (comm_.size() > 1) quiet_barrier(comm_);
    failure = broadcast_string(comm_, failure);
    // Agreed by that broadcast; the message names the configuration.
    if (!failure.empty()) throw Error(AgreedOnEveryRank{}, 0, "", failure);
    report(nullptr);
    return comm_.rank() == 0 ? rows_ : std::vector<StudyRow>{};
  }

 private:
  static std::string key_of(const StudyConfiguration& c, const std::string& policy) {
    return factors_of(c, policy).key();
  }

  void run_measured(const StudyConfiguration& c) {
    report(&c);
    const auto start = Clock::now();
    const Job job = study_job(c, config_);
    std::vector<nlohmann::ordered_json> summaries;
    for (const std::string& name : c.phase->policies) {
      const Policy& policy = find_policy(name);
      Job j = job;
      j.out = options_.out / "runs" / file_safe(c.name()) / (name + ".cdb");
      // Planned alike on every rank (the config's plans were checked up
      // front); agreed all the same, so that only an Error leaves run().
      std::optional<PolicyPlan> plan;
      all_or_none(comm_, "planning " + c.name() + ": " + name, [&] {
        plan = policy.make_plan(j.plan_request(comm_.size()));
        plan->plan.validate();
      });
      RunOptions options{.policy = name,
                         .threads = config_.threads,
                         .write_images = config_.write_images,
                         .touch_memory = options_.touch_memory};
      summaries.push_back(run_policy(comm_, j, *plan, policy, options, config_.repeat,
                                     summaries.empty() ? nullptr : &summaries.front()));
    }
    all_or_none(comm_, "writing results.csv", [&] {
      if (comm_.rank() != 0) return;
      const MeasuredRun costs =
          parse_measured_run(summaries.front().dump(), "traditional's run.json", std::nullopt);
      const nlohmann::json per_rank = nlohmann::json(summaries.front()["per_rank"]);
      add(rows_of(c, "measured", summaries, costs, per_rank, "measured"), c, costs);
    });
    finished(c, start, false);
  }

  void run_simulated(const StudyConfiguration& c) {
    report(&c);
    const auto start = Clock::now();
    const std::string key = synth_key(c);
    const bool measuring = !synth_text_.contains(key) && !fs::exists(synth_path(c));
    const std::string& text = synth_text(c);
    MeasuredRun run = parse_measured_run(text, synth_path(c).string(), c.ranks);
    run.job.budget_bytes = parse_bytes(c.budget);
    run.job.compositor = study_job(c, config_).compositor;
    for (double& r : run.render) r *= config_.render_cost_scale;
    const NetworkModel network = study_network(config_);
    const ImageCostModel costs(run, network);
    std::vector<nlohmann::ordered_json> summaries;
    for (const std::string& name : c.phase->policies) {
      const Policy& policy = find_policy(name);
      try {
        summaries.push_back(prediction_summary(policy, run, predict(policy, run, costs), network));
      } catch (const BudgetError& e) {
        throw std::runtime_error(
            fmt::format("{}: {}: budget {}: {}", c.name(), name, c.budget, e.what()));
      }
    }
    const nlohmann::json file = nlohmann::json::parse(text);
    nlohmann::json per_rank;
    for (const auto& counts : file["rank_counts"]) {
      if (counts["ranks"] == c.ranks) per_rank = counts["per_rank"];
    }
    add(rows_of(c, "simulated", summaries, run, per_rank, network.name), c, run);
    finished(c, start, measuring);
  }

  fs::path synth_path(const StudyConfiguration& c) const {
    return options_.out / "costs" / (file_safe(synth_key(c)) + ".json");
  }

  // The synth-trace text for `c`'s job, measured once for every rank count
  // the remaining configurations of that job need, and kept in costs/.
  const std::string& synth_text(const StudyConfiguration& c) {
    const std::string key = synth_key(c);
    if (auto it = synth_text_.find(key); it != synth_text_.end()) return it->second;
    std::vector<int> ranks;
    for (const StudyConfiguration* other : pending_) {
      if (!other->measured && synth_key(*other) == key &&
          std::find(ranks.begin(), ranks.end(), other->ranks) == ranks.end()) {
        ranks.push_back(other->ranks);
      }
    }
    const fs::path path = synth_path(c);
    const Job job = study_job(c, config_);
    int measured_width = 0, measured_height = 0;
    measured_size(job, measured_width, measured_height);
    // A file of an earlier run of this study, or of the study --reuse-costs
    // names, that holds every rank count needed at the same measured size.
    for (const fs::path& held :
         {path, options_.reuse_costs.empty() ? fs::path()
                                             : options_.reuse_costs / "costs" / path.filename()}) {
      if (held.empty() || !fs::exists(held)) continue;
      const std::string text = file_text(held);
      bool complete = true;
      try {
        const nlohmann::json file = nlohmann::json::parse(text);
        complete = file.at("measured_width") == measured_width &&
                   file.at("measured_height") == measured_height &&
                   file.value("ray_sample", 0) == config_.ray_sample;
        std::set<int> counts;
        for (const auto& r : file.at("rank_counts")) {
          counts.insert(r.at("ranks").get<int>());
          // Measured before written spans and their places were kept: measured again.
          complete &= r.at("per_rank").at(0).contains("written_first");
        }
        for (int r : ranks) complete &= counts.contains(r);
      } catch (const std::exception&) {
        complete = false;
      }
      if (!complete) continue;
      if (held != path) {
        fs::create_directories(path.parent_path());
        write_synth_trace(path, text);
      }
      return synth_text_[key] = text;
    }
    SynthTraceConfig s = synth_trace_config(job, measured_width, measured_height, ranks);
    s.ray_sample = config_.ray_sample;
    s.threads = int(std::max(1u, std::thread::hardware_concurrency()));
    s.repeat = config_.synth_repeat;
    std::size_t blocks = 0;
    for (int r : ranks) blocks += std::size_t(r);
    std::size_t before = 0, phase = 0;
    const SynthTrace trace = measure_synth_trace(s, [&](const SynthTraceProgress& p) {
      // Rank counts report in order, the scaling check after the first.
      if (p.phase != phase) {
        if (phase < ranks.size()) before += std::size_t(ranks[phase]);
        phase = p.phase;
      }
      if (p.phase < ranks.size()) {
        activity_ = fmt::format("measuring render costs: {}/{} blocks", before + p.done, blocks);
      } else {
        activity_ = fmt::format("scaling check: {}/{} blocks", p.done, p.total);
      }
      report(&c);
    });
    activity_.clear();
    fs::create_directories(path.parent_path());
    if (std::string why = synth_trace_out_problem(path); !why.empty()) {
      throw std::runtime_error("costs: " + why);
    }
    write_synth_trace(path, synth_trace_json(trace));
    return synth_text_[key] = synth_trace_json(trace);
  }

  void measured_size(const Job& job, int& w, int& h) const {
    if (config_.measure_resolution.empty()) {
      w = job.width;
      h = job.height;
      return;
    }
    parse_resolution(config_.measure_resolution, w, h);
    if (w > job.width || h > job.height || !same_aspect(job.width, job.height, w, h)) {
      // Checked by study_config_problem before any work.
      default_measured_size(job.width, job.height, std::max(w, h), w, h);
    }
  }

  // Rank 0: the configuration's rows join results.csv, written whole and
  // atomically, so that a kill leaves the last complete configuration.
  void add(std::vector<StudyRow> rows, const StudyConfiguration& c, const MeasuredRun& costs) {
    for (StudyRow& r : rows) rows_.push_back(std::move(r));
    std::string csv = study_csv_header() + "\n";
    nlohmann::ordered_json json = nlohmann::ordered_json::array();
    for (const StudyRow& r : rows_) {
      csv += study_csv_line(r) + "\n";
      json.push_back(study_row_json(r));
    }
    write_owned_file(options_.out / "results.csv", csv);
    write_owned_file(options_.out / "results.json", json.dump(1) + "\n");
    // The paper's Figure 3: static images, the phase's most images and first rank count.
    const StudyPhase& p = *c.phase;
    const std::string profile = fmt::format("{}-{}", c.workload, c.camera);
    if (c.image_type == "static" &&
        c.images == *std::max_element(p.images.begin(), p.images.end()) &&
        c.budget == p.budgets.front() && !profiles_.contains(profile) &&
        (p.ranks.front() == 0 ? comm_.size() : p.ranks.front()) == c.ranks) {
      profiles_.insert(profile);
      fs::create_directories(options_.out / "figure3");
      write_owned_file(options_.out / "figure3" / (file_safe(profile) + ".csv"),
                       render_profile_csv(costs));
      // What the profile is of, for the plot's panel title.
      const nlohmann::ordered_json about = {{"phase", p.name},
                                            {"mode", c.measured ? "measured" : "simulated"},
                                            {"ranks", c.ranks},
                                            {"images", c.images},
                                            {"resolution", c.resolution},
                                            {"image_type", c.image_type}};
      write_owned_file(options_.out / "figure3" / (file_safe(profile) + ".json"),
                       about.dump() + "\n");
    }
  }

  void finished(const StudyConfiguration& c, Clock::time_point start, bool measured_costs) {
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    durations_[{c.measured, measured_costs}].push_back(seconds);
    finished_.insert(&c);
  }

  void report(const StudyConfiguration* current) {
    if (comm_.rank() != 0 || !progress_) return;
    StudyProgress p;
    p.done = finished_.size() + skipped_;
    p.total = total_;
    p.skipped = skipped_;
    p.current = current;
    p.activity = activity_;
    p.elapsed_seconds = std::chrono::duration<double>(Clock::now() - started_).count();
    // Time left at the mean time of configurations of the same kind so far.
    {
      std::set<std::string> costs_held;
      for (const auto& [key, text] : synth_text_) costs_held.insert(key);
      double left = 0;
      for (const StudyConfiguration* next : pending_) {
        if (finished_.contains(next)) continue;
        const StudyConfiguration& c = *next;
        const bool measuring = !c.measured && !costs_held.contains(synth_key(c));
        if (measuring) costs_held.insert(synth_key(c));
        left += mean_duration(c.measured, measuring);
      }
      p.left_seconds = left;
    }
    progress_(p);
  }

  double mean_duration(bool measured, bool measuring) const {
    for (auto key : {std::pair{measured, measuring}, std::pair{measured, false}}) {
      auto it = durations_.find(key);
      if (it != durations_.end() && !it->second.empty()) {
        double sum = 0;
        for (double d : it->second) sum += d;
        return sum / double(it->second.size());
      }
    }
    return 0;
  }

  const Comm& comm_;
  const StudyConfig& config_;
  const StudyOptions& options_;
  std::function<void(const StudyProgress&)> progress_;
  std::vector<StudyRow> rows_;
  std::map<std::string, std::string> synth_text_;
  std::set<std::string> profiles_;
  std::map<std::pair<bool, bool>, std::vector<double>> durations_;
  std::vector<const StudyConfiguration*> pending_;
  std::set<const StudyConfiguration*> finished_;
  std::size_t skipped_ = 0, total_ = 0;
  std::string activity_;
  Clock::time_point started_ = Clock::now();
};

}  // namespace

nlohmann::ordered_json study_row_json(const StudyRow& r) {
  return {{"phase", r.phase},
          {"mode", r.mode},
          {"policy", r.policy},
          {"paper_algorithm", r.paper_algorithm},
          {"workload", r.workload},
          {"camera", r.camera},
          {"image_type", r.image_type},
          {"images", r.images},
          {"resolution", r.resolution},
          {"ranks", r.ranks},
          {"budget", r.budget},
          {"cells", r.cells},
          {"batch_size", r.batch_size},
          {"total_seconds", r.total_seconds},
          {"render_seconds", r.render_seconds},
          {"composite_seconds", r.composite_seconds},
          {"gather_seconds", r.gather_seconds},
          {"write_seconds", r.write_seconds},
          {"render_sum_of_max_seconds", r.render_sum_of_max_seconds},
          {"render_max_of_sum_seconds", r.render_max_of_sum_seconds},
          {"speedup_over_traditional", r.speedup_over_traditional},
          {"max_over_mean_triangles", r.max_over_mean_triangles},
          {"share_of_ranks_with_geometry", r.share_of_ranks_with_geometry},
          {"peak_reserved_bytes", r.peak_reserved_bytes},
          {"network", r.network}};
}

std::string StudyRow::key() const {
  return fmt::format("{},{},{},{},{},{},{},{},{},{}", phase, policy, workload, camera, image_type,
                     images, resolution, ranks, budget, cells);
}

std::string study_csv_header() {
  std::string h;
  for (const char* c : kColumns) h += (h.empty() ? "" : ",") + std::string(c);
  return h;
}

std::string study_csv_line(const StudyRow& r) {
  return fmt::format(
      "{},{},{},{},{},{},{},{},{},{},{},{},{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},"
      "{:.9g},{:.6g},{:.6g},{:.0f},{}",
      r.phase, r.mode, r.policy, r.paper_algorithm, r.workload, r.camera, r.image_type, r.images,
      r.resolution, r.ranks, r.budget, r.cells, r.batch_size, r.total_seconds, r.render_seconds,
      r.composite_seconds, r.gather_seconds, r.write_seconds, r.render_sum_of_max_seconds,
      r.render_max_of_sum_seconds, r.speedup_over_traditional, r.max_over_mean_triangles,
      r.share_of_ranks_with_geometry, r.peak_reserved_bytes, r.network);
}

std::vector<StudyRow> read_study_csv(const std::string& text, const std::string& origin) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line != study_csv_header()) {
    throw std::invalid_argument(origin +
                                ": line 1: not the header of a results.csv of this version");
  }
  std::vector<StudyRow> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    const std::vector<std::string> f = split(line, ',');
    auto fail = [&](const std::string& what) {
      throw std::invalid_argument(fmt::format("{}: line {}: {}", origin, number, what));
    };
    if (f.size() != kColumnCount) {
      fail(fmt::format("{} fields, expected {}", f.size(), kColumnCount));
    }
    auto number_of = [&](std::size_t k) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(f[k], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != f[k].size()) {
        fail(fmt::format("{}: '{}' is not a number", kColumns[k], f[k]));
      }
      return v;
    };
    StudyRow r;
    std::size_t k = 0;
    r.phase = f[k++];
    r.mode = f[k++];
    r.policy = f[k++];
    r.paper_algorithm = f[k++];
    r.workload = f[k++];
    r.camera = f[k++];
    r.image_type = f[k++];
    r.images = int(number_of(k++));
    r.resolution = f[k++];
    r.ranks = int(number_of(k++));
    r.budget = f[k++];
    r.cells = int(number_of(k++));
    r.batch_size = int(number_of(k++));
    for (double* v : {&r.total_seconds, &r.render_seconds, &r.composite_seconds, &r.gather_seconds,
                      &r.write_seconds, &r.render_sum_of_max_seconds, &r.render_max_of_sum_seconds,
                      &r.speedup_over_traditional, &r.max_over_mean_triangles,
                      &r.share_of_ranks_with_geometry, &r.peak_reserved_bytes}) {
      *v = number_of(k++);
    }
    r.network = f[k++];
    if (r.mode != "measured" && r.mode != "simulated") {
      fail("mode: '" + r.mode + "' (allowed: measured, simulated)");
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string StudyConfiguration::name() const {
  return fmt::format("{}-{}-{}-{}-{}-{}-p{}-{}", phase->name, workload, camera, image_type, images,
                     resolution, ranks, budget);
}

std::vector<StudyConfiguration> study_configurations(const StudyConfig& config,
                                                     int launched_ranks) {
  std::vector<StudyConfiguration> out;
  for (const StudyPhase& p : config.phases) {
    std::vector<StudyConfiguration> phase;
    for (const std::string& w : p.workloads)
      for (const std::string& c : p.cameras)
        for (const std::string& t : p.image_types)
          for (int n : p.images)
            for (const std::string& res : p.resolutions)
              for (int r : p.ranks)
                for (const std::string& b : p.budgets) {
                  const int ranks = r == 0 ? launched_ranks : r;
                  phase.push_back({&p, w, c, t, n, res, ranks, b, ranks == launched_ranks});
                }
    std::stable_partition(phase.begin(), phase.end(),
                          [](const StudyConfiguration& c) { return c.measured; });
    out.insert(out.end(), phase.begin(), phase.end());
  }
  return out;
}

std::string study_config_problem(const StudyConfig& config, int launched_ranks) {
  for (const StudyPhase& p : config.phases) {
    for (int r : p.ranks) {
      if (r != 0) continue;
      if (std::string why = cells_problem(p.cells, launched_ranks); !why.empty()) {
        return fmt::format("phase '{}': ranks (the {} the study runs on): {}", p.name,
                           launched_ranks, why);
      }
    }
    if (config.measure_resolution.empty()) continue;
    int w = 0, h = 0;
    parse_resolution(config.measure_resolution, w, h);
    for (const std::string& res : p.resolutions) {
      int W = 0, H = 0;
      parse_resolution(res, W, H);
      if (w > W || h > H || !same_aspect(W, H, w, h)) {
        return fmt::format(
            "measure_resolution: {} is not a reduced size of phase '{}''s resolution {} (no "
            "larger, the same aspect to one pixel)",
            config.measure_resolution, p.name, res);
      }
    }
  }
  return {};
}

std::string study_out_problem(const Comm& comm, const StudyConfig& config,
                              const StudyOptions& options) {
  const fs::path& out = options.out;
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  std::string why = writable_dir_problem(comm, parent);  // collective
  // Rank 0 looks alone: whatever it meets (a file system error) is its
  // answer, so that every rank still meets it at the broadcast below.
  if (comm.rank() == 0 && why.empty()) {
    try {
      std::error_code ec;
      const fs::path config_file = out / "config.json";
      if (fs::exists(out, ec) && !fs::is_directory(out, ec)) {
        why = "'" + out.string() + "' exists and is not a directory";
      } else if (fs::is_directory(out, ec) && !fs::is_empty(out, ec)) {
        if (!fs::exists(config_file) || !owned_file_problem(config_file).empty()) {
          why = "'" + out.string() +
                "' holds files this program did not write; choose an empty or new directory";
        } else if (!options.resume) {
          why = "'" + out.string() +
                "' holds a study already; continue it with --resume, or choose another --out";
        } else {
          std::ifstream in(config_file);
          nlohmann::ordered_json held;
          try {
            held = nlohmann::ordered_json::parse(in);
          } catch (const std::exception&) {
          }
          if (held != study_config_json(config)) {
            why = "'" + out.string() +
                  "' holds a study of another config; --resume continues only the same one";
          }
          // The same config with another default network (gemini before cab)
          // would mix two machines in one table.
          const std::string network = study_network(config).name;
          const fs::path results = out / "results.csv";
          if (why.empty() && fs::exists(results)) {
            try {
              for (const StudyRow& r : read_study_csv(file_text(results), results.string())) {
                if (r.mode != "simulated" || r.network == network) continue;
                why = "'" + out.string() + "' holds cells simulated on network '" + r.network +
                      "', and this config runs on '" + network + "'; choose another --out";
                break;
              }
            } catch (const std::exception& e) {
              why = e.what();  // every rank hears it, as below
            }
          }
        }
      }
    } catch (const std::exception& e) {
      why = e.what();
    }
  }
  return broadcast_string(comm, why);
}

std::unique_ptr<OutputLock> claim_study_out(const Comm& comm, const StudyConfig& config,
                                            const StudyOptions& options) {
  std::string why = study_out_problem(comm, config, options);
  std::unique_ptr<OutputLock> lock;
  if (why.empty() && comm.rank() == 0) {
    try {
      lock = std::make_unique<OutputLock>(options.out);
    } catch (const std::exception& e) {
      why = e.what();
    }
  }
  why = broadcast_string(comm, why);
  if (!why.empty()) {
    // Agreed by that broadcast: rank 0 looked and locked for every rank.
    throw Error(AgreedOnEveryRank{}, 0, "claiming the output directory", why, ErrorKind::bad_input);
  }
  return lock;
}

std::vector<StudyRow> run_study(const Comm& comm, const StudyConfig& config,
                                const StudyOptions& options,
                                const std::function<void(const StudyProgress&)>& progress) {
  return Study(comm, config, options, progress).run();
}

}  // namespace cinesched
