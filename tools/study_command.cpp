// `cinesched study`: the paper's experiment matrix (or any other) as one
// command: cells run here or simulated, results.csv, the paper's tables
// beside ours, and the plots.
#include <fmt/format.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <filesystem>
#include <iostream>

#include "runtime/error.hpp"
#include "study/study.hpp"
#include "study/study_tables.hpp"
#include "tasks/database_directory.hpp"
#include "tools/commands.hpp"
#include "tools/first_touch.hpp"
#include "tools/progress_line.hpp"

extern char** environ;

namespace cinesched {
namespace {

namespace fs = std::filesystem;

std::string html_escaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// report.html: the tables and the plots of `dir` on one page, for a browser
// (no script, no network; the plots are the PNGs beside it).
std::string study_report_html(const fs::path& dir, const StudyTables& tables,
                              const std::string& note) {
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<title>cinesched study</title>\n<style>\nbody { font: 14px system-ui, sans-serif; "
      "margin: 24px; max-width: 1100px; }\ntable { border-collapse: collapse; margin: 8px 0 "
      "24px; }\nth, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }\n"
      "th { background: #f3f3f3; }\nimg { max-width: 100%; margin: 8px 0 24px; }\n"
      "</style>\n</head>\n<body>\n<h1>cinesched study: " +
      html_escaped(dir.filename().string()) +
      "</h1>\n<p>Results in <code>results.csv</code>, the tables as CSV and markdown in "
      "<code>tables/</code>.</p>\n";
  auto table_html = [&](const StudyTable& t) {
    html += "<h2>" + html_escaped(t.title) + "</h2>\n<table>\n<tr>";
    for (const std::string& c : t.columns) html += "<th>" + html_escaped(c) + "</th>";
    html += "</tr>\n";
    for (const auto& row : t.rows) {
      html += "<tr>";
      for (const std::string& cell : row) html += "<td>" + html_escaped(cell) + "</td>";
      html += "</tr>\n";
    }
    html += "</table>\n";
  };
  for (const StudyTable& t : tables.tables) table_html(t);
  html += "<p>" + html_escaped(note) + "</p>\n";
  if (!tables.most_different.rows.empty()) table_html(tables.most_different);
  for (const char* plot : {"speedups", "figure1", "figure2", "figure3"}) {
    const std::string file = std::string("plots/") + plot + ".png";
    if (fs::exists(dir / file))
      html +=
          "<h2>" + std::string(plot) + "</h2>\n<img src=\"" + file + "\" alt=\"" + plot + "\">\n";
  }
  return html + "</body>\n</html>\n";
}

// The plotting script beside the sources, or where `install` puts it.
fs::path plot_script() {
  const fs::path source = fs::path(CINESCHED_SOURCE_DIR) / "tools" / "study_plots.py";
  if (fs::exists(source)) return source;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return exe.parent_path().parent_path() / "share" / "cinesched" / "study_plots.py";
}

// Runs Debian's python3 (it has matplotlib; a pyenv python3 on PATH may not)
// on the script; returns why it did not work, or "".
std::string make_plots(const fs::path& out) {
  const fs::path script = plot_script();
  const char* python = "/usr/bin/python3";
  if (!fs::exists(python))
    return "/usr/bin/python3 is missing (apt-get install python3-matplotlib)";
  if (!fs::exists(script)) return "'" + script.string() + "' is missing";
  std::string s = script.string(), o = out.string();
  char* argv[] = {const_cast<char*>(python), s.data(), o.data(), nullptr};
  pid_t pid = 0;
  if (int rc = posix_spawn(&pid, python, nullptr, nullptr, argv, environ); rc != 0) {
    return fmt::format("cannot start {}: {}", python, std::strerror(rc));
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return fmt::format("{} {} {} failed (status {})", python, s, o, status);
  }
  return {};
}

std::string describe(const StudyConfiguration& c) {
  return fmt::format("{}: {} {} {} {} images {} {} ranks{}", c.phase->name, c.workload, c.camera,
                     c.image_type, c.images, c.resolution, c.ranks,
                     c.budget == "unlimited" ? std::string() : " budget " + c.budget);
}

// The study's progress on one status line.
std::function<void(const StudyProgress&)> progress_printer(ProgressLine& line) {
  return [&line](const StudyProgress& p) {
    if (!p.current) {
      line.finish(fmt::format("study: {} of {} configurations done ({} kept from before) in {}",
                              p.done, p.total, p.skipped, format_duration(p.elapsed_seconds)));
      return;
    }
    line.update([&] {
      return fmt::format("study: {}/{} · {}{} · {} elapsed, ~{} left", p.done + 1, p.total,
                         describe(*p.current),
                         p.activity.empty() ? std::string() : " (" + p.activity + ")",
                         format_duration(p.elapsed_seconds), format_duration(p.left_seconds));
    });
  };
}

// The flags as typed.
struct StudyFlags {
  std::string config;
  std::string out;
  bool resume = false;
  bool no_plots = false;
  std::string reuse_costs;
};

void add_study_flags(CLI::App& cmd, StudyFlags& flags) {
  cmd.add_option("--config", flags.config,
                 std::string("a JSON config file, or a built-in one: ") + kBuiltinStudyConfigs +
                     " (quick: minutes on 2 cores; paper: the paper's 552 tests, simulated)")
      ->required();
  cmd.add_option("--out", flags.out,
                 "the study's directory (new, empty, or a study's with --resume)")
      ->required();
  cmd.add_flag("--resume", flags.resume,
               "continue the study in --out: configurations already in its results.csv are kept");
  cmd.add_flag("--no-plots", flags.no_plots, "do not run tools/study_plots.py");
  cmd.add_option("--reuse-costs", flags.reuse_costs,
                 "another study's directory: its synth-trace costs (costs/) of the same jobs "
                 "are used instead of measuring them again")
      ->check(CLI::ExistingDirectory);
  cmd.footer(
      "Config keys: name, phases (a list; each a name and any factor), and per phase or at the "
      "top level the factors policies, workloads, cameras, image_types, images, resolutions, "
      "ranks (a list or A..B), budgets, cells; at the top level repeat, threads, write_images, "
      "network, measure_resolution, ray_sample, synth_repeat. See docs/STUDY.md.");
}

StudyOptions study_options(const StudyFlags& flags) {
  return {.out = fs::absolute(flags.out).lexically_normal(),
          .resume = flags.resume,
          .reuse_costs = flags.reuse_costs,
          // tools/main.cpp keeps freed memory in the heap.
          .touch_memory = touch_heap_pages};
}

// Each step below returns 0 to go on or the exit code, rank 0 having said why.

// --config read and checked, its meshes and plans too, before anything is
// written (collective).
int load_config(const Comm& comm, const StudyFlags& flags, StudyConfig& config) {
  try {
    config = load_study_config(comm, flags.config);
    if (std::string why = study_config_problem(config, comm.size()); !why.empty()) {
      throw StudyConfigError("--config: " + why);
    }
    // Meshes and plans, before anything is written (collective).
    if (std::string why = study_input_problem(comm, config); !why.empty()) {
      throw StudyConfigError("--config: " + why);
    }
  } catch (const std::invalid_argument& e) {
    if (comm.rank() == 0) std::cerr << "cinesched study: " << e.what() << '\n';
    return kUsageError;
  }
  return 0;
}

// --out claimed for the study: `lock` holds it until the command ends.
int claim_out(const Comm& comm, const StudyConfig& config, const StudyOptions& options,
              std::unique_ptr<OutputLock>& lock) {
  try {
    lock = claim_study_out(comm, config, options);
  } catch (const Error& e) {  // agreed: every rank returns here
    if (comm.rank() == 0) std::cerr << "cinesched study: --out: " << e.message() << '\n';
    return kUsageError;
  }
  return 0;
}

// The study's cells, run or simulated, into `rows`, with its progress on
// rank 0's status line (collective).
int run_cells(const Comm& comm, const StudyConfig& config, const StudyOptions& options,
              std::vector<StudyRow>& rows) {
  const bool speak = comm.rank() == 0;
  ProgressLine line(stderr, speak && spdlog::get_level() <= spdlog::level::info);
  const auto on_progress = progress_printer(line);
  try {
    rows = run_study(comm, config, options, on_progress);
  } catch (const Error& e) {
    // Agreed: every rank returns here. A simulated configuration's failure
    // (no task) names its configuration itself.
    if (speak)
      std::cerr << "cinesched study: " << (e.task().empty() ? e.message() : e.what()) << '\n';
    return e.kind() == ErrorKind::bad_input ? kUsageError : kRunFailed;
  } catch (const std::exception& e) {
    // Not agreed (an MPI call that failed, memory on one rank): the other
    // ranks may be inside a collective, so the job ends.
    spdlog::error("rank {}: {}", comm.rank(), error_text(e));
    spdlog::default_logger()->flush();
    comm.abort(kRunFailed);
  }
  return 0;
}

// The tables, the plots and report.html written beside results.csv, and
// where they are printed (rank 0).
int write_report(const StudyFlags& flags, const StudyConfig& config, const StudyOptions& options,
                 const std::vector<StudyRow>& rows) {
  try {
    std::cout << write_study_tables(options.out, study_tables(rows, config));
  } catch (const std::exception& e) {
    std::cerr << "cinesched study: writing the tables: " << e.what() << '\n';
    return kRunFailed;
  }
  if (!flags.no_plots) {
    if (std::string problem = make_plots(options.out); !problem.empty()) {
      spdlog::warn("rank 0: plots not made: {}", problem);
    }
  }
  try {
    const StudyTables tables = study_tables(rows, config);
    write_owned_file(options.out / "report.html",
                     study_report_html(options.out, tables, spearman_note(tables)));
  } catch (const std::exception& e) {
    std::cerr << "cinesched study: writing report.html: " << e.what() << '\n';
    return kRunFailed;
  }
  std::cout << "study: " << options.out.string() << "/results.csv (" << rows.size()
            << " cells); open " << (options.out / "report.html").string() << "\n";
  return 0;
}

}  // namespace

CommandRunner add_study_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "study",
      "run a factor matrix of policies (the paper's, or a config's): cells at the rank count "
      "it runs on are measured, the others simulated by replay on synth-trace costs; writes "
      "results.csv/json, the paper's tables beside ours and the plots");
  auto flags = std::make_shared<StudyFlags>();
  add_study_flags(*cmd, *flags);
  return [flags](const Comm& comm) {
    const StudyOptions options = study_options(*flags);
    StudyConfig config;
    if (int code = load_config(comm, *flags, config); code != 0) return code;
    std::unique_ptr<OutputLock> lock;
    if (int code = claim_out(comm, config, options, lock); code != 0) return code;
    std::vector<StudyRow> rows;
    if (int code = run_cells(comm, config, options, rows); code != 0) return code;
    return comm.rank() == 0 ? write_report(*flags, config, options, rows) : 0;
  };
}

}  // namespace cinesched
