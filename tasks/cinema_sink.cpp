#include "tasks/cinema_sink.hpp"

#include <fmt/format.h>

#include <fstream>
#include <stdexcept>

#include "runtime/log.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_viewer.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_files.hpp"

namespace cinesched {
namespace fs = std::filesystem;

std::string cinema_image_name(double time, int view, ImageType type) {
  return fmt::format("time_{:.6f}_view_{:04d}.{}", time, view, image_file_extension(type));
}

CinemaSink::CinemaSink(fs::path dir, CinemaSinkOptions options) : options_(options) {
  if (dir.empty()) throw std::invalid_argument("CinemaSink: the database path is empty");
  dir_ = fs::absolute(dir).lexically_normal();
  if (!dir_.has_filename()) dir_ = dir_.parent_path();  // "db.cdb/" is db.cdb
}

CinemaSink::~CinemaSink() = default;

void CinemaSink::begin_step(const StepInfo&, const Comm& comm, const Logger& log) {
  std::string staging;
  all_or_none(comm, "opening the Cinema database", [&] {
    if (comm.rank() != 0) return;
    if (!sealed_once_) {
      // Checked before the lock makes any directory, and again under it.
      if (std::string why = database_replace_problem(dir_); !why.empty())
        throw std::invalid_argument(why);
      try {
        if (!lock_) lock_ = std::make_unique<OutputLock>(dir_);
      } catch (const OutputBusy& e) {
        throw std::invalid_argument(e.what());  // another run's output: the caller's to fix
      }
      if (std::string why = database_replace_problem(dir_); !why.empty())
        throw std::invalid_argument(why);
      const fs::path resumed = options_.resume ? options_.resume->staged : fs::path();
      for (const std::string& action : recover_interrupted(dir_, resumed)) log->info("{}", action);
      staged_ = std::make_unique<StagedDatabase>(dir_, options_.job, resumed);
    } else {
      staged_ = std::make_unique<StagedDatabase>(dir_, options_.job);
    }
    if (sealed_once_ && options_.layout == CinemaSinkOptions::Layout::time_steps)
      staged_->carry_over(dir_);
    staging = staged_->dir().string();
  });
  staging_ = broadcast_string(comm, staging);
}

std::string CinemaSink::file_name(const StepInfo& step, int view) const {
  return options_.layout == CinemaSinkOptions::Layout::time_steps
             ? cinema_image_name(step.time, view, step.type)
             : image_file_name(options_.resume ? options_.resume->view_numbers.at(view) : view,
                               step.type);
}

void CinemaSink::consume(const StepInfo& step, int view, const Image& image) {
  if (options_.write_images) write_image_file(image, staging_ / file_name(step, view));
}

void CinemaSink::end_step(const StepInfo& step, bool succeeded, const Comm& comm,
                          const Logger& log) {
  all_or_none(comm, "sealing the Cinema database", [&] {
    if (comm.rank() != 0) return;
    if (!succeeded) {
      staged_.reset();  // removes the staging directory: `dir_` stays as it was
      return;
    }
    if (options_.write_images) {
      write_data_csv(step);
      write_cinema_viewer(staged_->dir());
    }
    if (options_.seal_at_end_of_step) seal_locked(&step, {}, log);
  });
}

void CinemaSink::seal(const Comm& comm, const std::map<std::string, std::string>& files,
                      const Logger& log) {
  all_or_none(comm, "sealing the Cinema database", [&] {
    if (comm.rank() != 0) return;
    if (!staged_) throw std::logic_error("CinemaSink::seal: no step is staged");
    seal_locked(nullptr, files, log);
  });
}

void CinemaSink::write_data_csv(const StepInfo& step) {
  if (options_.layout == CinemaSinkOptions::Layout::one_image_set) {
    write_cinema_csv(staged_->dir(), options_.resume ? options_.resume->all_views : *step.views,
                     step.type);
    return;
  }
  staged_rows_ = rows_;
  for (std::size_t v = 0; v < step.views->size(); ++v) {
    const View& view = (*step.views)[v];
    staged_rows_[{step.time, int(v)}] = {step.cycle, view.phi, view.theta, file_name(step, int(v))};
  }
  const fs::path csv = staged_->dir() / "data.csv", tmp = staged_->dir() / ".data.csv.tmp";
  {
    std::ofstream out(tmp);
    out << "time,cycle,view,phi,theta,FILE\n";
    // {:.6f} always prints a decimal point, which keeps the float columns float.
    for (const auto& [key, row] : staged_rows_)
      out << fmt::format("{:.6f},{},{},{:.6f},{:.6f},{}\n", key.first, row.cycle, key.second,
                         row.phi, row.theta, row.file);
    if (!out.flush()) throw std::runtime_error("cannot write " + csv.string());
  }
  fs::rename(tmp, csv);  // replaces the link to the last step's, never writes through it
}

void CinemaSink::seal_locked(const StepInfo* step, const std::map<std::string, std::string>& files,
                             const Logger& log) {
  for (const auto& [name, text] : files) {
    const fs::path path = staged_->dir() / name, tmp = staged_->dir() / ("." + name + ".tmp");
    {
      std::ofstream out(tmp);
      out << text;
      if (!out.flush()) throw std::runtime_error("cannot write " + path.string());
    }
    fs::rename(tmp, path);
  }
  staged_->seal();
  staged_.reset();
  rows_ = std::move(staged_rows_);
  staged_rows_.clear();
  sealed_once_ = true;
  if (step) {
    log->info("Cinema database {}: {} images after step {} (time {})", dir_.string(), rows_.size(),
              step->index, step->time);
  } else {
    log->info("Cinema database written to {}", dir_.string());
  }
}

}  // namespace cinesched
