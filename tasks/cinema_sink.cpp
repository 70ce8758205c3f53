#include "tasks/cinema_sink.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "runtime/log.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_viewer.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_files.hpp"
#include "tasks/shared_directory.hpp"
#include "tasks/time_step_database.hpp"

namespace cinesched {
namespace fs = std::filesystem;

CinemaSink::CinemaSink(fs::path dir, CinemaSinkOptions options) : options_(std::move(options)) {
  if (dir.empty()) throw std::invalid_argument("CinemaSink: the database path is empty");
  dir_ = fs::absolute(dir).lexically_normal();
  if (!dir_.has_filename()) dir_ = dir_.parent_path();  // "db.cdb/" is db.cdb
  if (time_steps() &&
      (!options_.write_images || !options_.seal_at_end_of_step || options_.resume)) {
    throw std::invalid_argument(
        "CinemaSink: write_images = false, seal_at_end_of_step = false and resume are options "
        "of the one_image_set layout");
  }
  if (!time_steps() && options_.restart_cycle) {
    throw std::invalid_argument("CinemaSink: restart_cycle is an option of the time_steps layout");
  }
}

CinemaSink::~CinemaSink() {
  if (series_ && sealed_once_) {
    try {
      series_->abort_step();  // a step begun and never ended leaves no files
    } catch (const std::exception&) {
      // Named by no row: removed when the database is next continued.
    }
  }
}

// Rank 0, at the first step: what `dir_` holds checked, the lock taken,
// what a killed run left put right.
void CinemaSink::open(const Logger& log) {
  // Checked before the lock makes any directory, and again under it.
  for (int pass = 0; pass < 2; ++pass) {
    if (std::string why = database_replace_problem(dir_); !why.empty())
      throw std::invalid_argument(why);
    if (options_.restart_cycle && sealed_layout(dir_) == SealedLayout::listed_files) {
      throw std::invalid_argument(
          "'" + dir_.string() +
          "' is a database whose manifest lists its files (one image set, as the CLI writes, or "
          "time steps as a cinesched before the time_steps layout wrote them): a restart "
          "continues only a time_steps database");
    }
    if (pass == 1) break;
    try {
      if (!lock_) lock_ = std::make_unique<OutputLock>(dir_);
    } catch (const OutputBusy& e) {
      throw std::invalid_argument(e.what());  // another run's output: the caller's to fix
    }
  }
  const fs::path resumed = options_.resume ? options_.resume->staged : fs::path();
  for (const std::string& action : recover_interrupted(dir_, resumed)) log->info("{}", action);
}

void CinemaSink::begin_step(const StepInfo& step, const Comm& comm, const Logger& log) {
  std::string step_dir;
  all_or_none(comm, "opening the Cinema database", [&] {
    if (comm.rank() != 0) return;
    if (time_steps()) {
      begin_time_step(log);
      step_dir = series_->begin_step(step.cycle, step.time).string();
    } else {
      if (!sealed_once_) open(log);
      begin_one_image_set();
      step_dir = staged_->dir().string();
    }
  });
  step_dir_ = broadcast_string(comm, step_dir);
  if (!probed_ && options_.write_images) {
    // Before anything is rendered: rank 0 publishes files every rank writes.
    check_shared_directory(comm, step_dir_);
    probed_ = true;
  }
}

void CinemaSink::begin_one_image_set() {
  if (!sealed_once_) {
    const fs::path resumed = options_.resume ? options_.resume->staged : fs::path();
    staged_ = std::make_unique<StagedDatabase>(dir_, options_.job, resumed);
  } else {
    staged_ = std::make_unique<StagedDatabase>(dir_, options_.job);
  }
}

void CinemaSink::begin_time_step(const Logger& log) {
  if (series_) return;  // continued in place, or staged by a step that failed
  if (!lock_) open(log);
  // Asked again after a failure: a database that could not be continued
  // is never replaced instead.
  if (options_.restart_cycle && sealed_layout(dir_) == SealedLayout::time_steps) {
    std::vector<std::string> actions;
    series_ = std::make_unique<TimeStepDatabase>(
        TimeStepDatabase::reopen(dir_, *options_.restart_cycle, actions));
    for (const std::string& action : actions) log->info("{}", action);
    log->info("Cinema database {}: continued at cycle {} with {} images", dir_.string(),
              *options_.restart_cycle, series_->rows());
    sealed_once_ = true;
    return;
  }
  if (options_.restart_cycle) {
    log->info("Cinema database {}: nothing to continue at cycle {}, a new database", dir_.string(),
              *options_.restart_cycle);
  }
  staged_ = std::make_unique<StagedDatabase>(dir_, options_.job);
  series_ = std::make_unique<TimeStepDatabase>(TimeStepDatabase::create(staged_->dir()));
}

std::string CinemaSink::file_name(const StepInfo& step, int view) const {
  return time_steps()
             ? time_step_image_name(step.cycle, view, step.type)
             : image_file_name(options_.resume ? options_.resume->view_numbers.at(view) : view,
                               step.type);
}

void CinemaSink::consume(const StepInfo& step, int view, const Image& image) {
  if (!options_.write_images) return;
  const fs::path path = step_dir_ / file_name(step, view);
  write_image_file(image, path);
  // Durable before data.csv names it; one_image_set syncs when it seals.
  if (time_steps()) sync_path(path);
}

void CinemaSink::end_step(const StepInfo& step, bool succeeded, const Comm& comm,
                          const Logger& log) {
  all_or_none(comm, "sealing the Cinema database", [&] {
    if (comm.rank() != 0) return;
    if (time_steps()) {
      end_time_step(step, succeeded, log);
      return;
    }
    if (!succeeded) {
      staged_.reset();  // removes the staging directory: `dir_` stays as it was
      return;
    }
    if (options_.write_images) {
      write_cinema_csv(staged_->dir(), options_.resume ? options_.resume->all_views : *step.views,
                       step.type);
      write_cinema_viewer(staged_->dir());
    }
    if (options_.seal_at_end_of_step) seal_locked(&step, {}, log);
  });
}

void CinemaSink::end_time_step(const StepInfo& step, bool succeeded, const Logger& log) {
  if (!series_) return;  // begin_step failed before the database was there
  if (sealed_once_) {
    try {
      if (!succeeded) {
        series_->abort_step();
        return;
      }
      series_->commit_step(*step.views, step.type);
    } catch (...) {
      series_->abort_step();
      throw;
    }
  } else {
    if (!succeeded) {
      // The staging directory goes with everything in it: `dir_` stays as
      // it was, and the next step stages anew.
      series_.reset();
      staged_.reset();
      return;
    }
    try {
      series_->commit_step(*step.views, step.type);
      staged_->seal(SealedLayout::time_steps);
    } catch (...) {
      series_.reset();
      staged_.reset();
      throw;
    }
    staged_.reset();
    series_->moved_to(dir_);
    sealed_once_ = true;
  }
  log->info("Cinema database {}: {} images after step {} (cycle {}, time {})", dir_.string(),
            series_->rows(), step.index, step.cycle, csv_time(step.time));
}

void CinemaSink::seal(const Comm& comm, const std::map<std::string, std::string>& files,
                      const Logger& log) {
  all_or_none(comm, "sealing the Cinema database", [&] {
    if (comm.rank() != 0) return;
    if (time_steps() || !staged_) throw std::logic_error("CinemaSink::seal: no step is staged");
    seal_locked(nullptr, files, log);
  });
}

void CinemaSink::seal_locked(const StepInfo* step, const std::map<std::string, std::string>& files,
                             const Logger& log) {
  // Synced by the seal, with every file it lists.
  for (const auto& [name, text] : files)
    write_file_atomically(staged_->dir() / name, text, {.sync = Sync::later});
  staged_->seal();
  staged_.reset();
  sealed_once_ = true;
  if (step) {
    log->info("Cinema database {}: {} images (step {})", dir_.string(), step->views->size(),
              step->index);
  } else {
    log->info("Cinema database written to {}", dir_.string());
  }
}

}  // namespace cinesched
