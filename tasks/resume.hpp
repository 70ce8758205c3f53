#pragma once
/// @brief Resuming a killed run: the images its staging directory kept.
///
/// Every run stages its database with the job its images depend on
/// (resume_job below). A run with --resume looks for what a killed run of
/// the same job left beside its output (tasks/database_directory.hpp),
/// keeps every image there that reads back whole at the job's size, and
/// renders only the others; the database it seals is the one an
/// uninterrupted run writes, file for file (run.json aside, which times the
/// images rendered).
#include <filesystem>
#include <string>
#include <vector>

#include "tasks/job.hpp"

namespace cinesched {

/// What the images of `job`'s database depend on, as a JSON object: the
/// workload (a mesh file's path, size and the CRC-32 of its contents too, read
/// whole here), cells, camera set, image count, type and resolution; not
/// the policy, ranks, threads or budget, which leave the images as they are.
std::string resume_job(const Job& job);

struct ResumePoint {
  bool complete = false;           // `db` is a sealed database of this job: nothing to render
  std::filesystem::path staged;    // a killed run's staging directory of this job, or ""
  std::vector<int> missing;        // the views to render (all of them when `staged` is "")
  std::vector<std::string> notes;  // what was kept and dropped, for the log
};

/// Where a run of `job` into the database `db` resumes. Call on one rank
/// with the OutputLock held: each kept image is read back (tasks/image_codecs.hpp),
/// and one that does not decode at the job's size is removed and rendered again.
ResumePoint find_resume_point(const Job& job, const std::filesystem::path& db);

/// `job` restricted to the views `missing` (Job::subset); `job` itself if
/// that is all of them.
Job job_for_views(const Job& job, const std::vector<int>& missing);

}  // namespace cinesched
