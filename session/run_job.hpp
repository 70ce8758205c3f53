#pragma once
/// @brief run_job: one batch run of a Job's plan, as the CLI makes it.
///
/// A host of the Session like any other (session/session.hpp): the job's
/// workload is the step input (tasks/workload_step.hpp), the database at
/// `job.out` a CinemaSink (one image set, data.csv `image,phi,theta,FILE`),
/// sealed with run.json only after every rank succeeded, so a failed run
/// leaves no partial database behind and the one at `job.out` is never lost
/// (tasks/database_directory.hpp). Throws std::invalid_argument on every
/// rank, before any work, if `job.out` fails database_dir_problem, and
/// cinesched::Error on every rank if the run fails.
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runtime/comm.hpp"
#include "runtime/log.hpp"
#include "runtime/observer.hpp"
#include "runtime/plan.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_tasks.hpp"
#include "tasks/job.hpp"

namespace cinesched {

struct RunOptions {
  std::string policy;        // recorded in run.json
  int threads = 0;           // 0 = cores / ranks on the node
  std::string trace_path;    // Chrome trace JSON, written by rank 0 when set
  ImageCallback on_image;    // optional: final images as they are written
  std::string subimage_dir;  // set: every rank dumps its sub-images before compositing
  bool write_images =
      true;  // false: measure only; `job.out` gets run.json but no images or data.csv
  // Touch the plan's peak image bytes during setup (runtime/first_touch.hpp),
  // so that a single run's task times are those of every later time step.
  // Useful only where the heap keeps freed memory (tools/main.cpp).
  bool touch_memory_first = false;
  nlohmann::ordered_json extra;  // merged into run.json (policy details)
  Logger log;                    // null: silent
  // This rank's geometry, made once by a caller that checks it up front and
  // runs the job several times (the CLI's mesh files); null: run_job makes it.
  std::shared_ptr<const RankGeometry> geometry;
  std::vector<Observer*> observers;  // more observers of the executor (tests, hosts)
  // A killed run's staging directory of this job to continue (tasks/resume.hpp):
  // `job` then renders the views missing from it (Job::subset).
  std::filesystem::path resume_from;
  // Steps of the same plan rendered first, untimed, in the same Session, so
  // that the measured one finds its image memory as every later time step of
  // an in situ code does: recycled by the Session, not left to the heap
  // (which, for one rank of a no-gather job, returned it to the kernel: a
  // second run of its own took 20,668 page faults). run.json, the trace and
  // the sub-image dump are of the last step; sinks and on_image see every
  // step (the database keeps the last one's images). Not with resume_from.
  int warm_steps = 0;
};

/// Why rank 0 could not write each database directory of `dbs` (its parent
/// cannot be made or written, or it holds something other than an empty
/// directory or a database of `layout` this program wrote:
/// database_replace_problem), or ""; the same answer on every rank (collective).
std::string database_dir_problem(const Comm& comm, const std::vector<std::filesystem::path>& dbs,
                                 SealedLayout layout = SealedLayout::listed_files);

/// `dir` made absolute and normal, without a trailing separator: the path
/// the database really takes (its staging directory is a sibling).
std::filesystem::path database_path(const std::filesystem::path& dir);

/// Why rank 0 could not create or write in `dir`, or "" (collective).
std::string writable_dir_problem(const Comm& comm, const std::filesystem::path& dir);

/// Why rank 0 could not write the file `file`, or "" (collective): an
/// existing file need only be writable itself (a trace of an earlier run,
/// /dev/null), a new one needs a directory it can be made in.
std::string writable_file_problem(const Comm& comm, const std::filesystem::path& file);

/// Runs `plan` for `job` on every rank of `comm` (collective). Returns the
/// run summary (run.json's content) on rank 0, an empty object elsewhere.
/// A task that fails throws cinesched::Error on every rank, and no database
/// is written (runtime/executor.hpp).
nlohmann::ordered_json run_job(const Job& job, const Plan& plan, const Comm& comm,
                               const RunOptions& options);

}  // namespace cinesched
