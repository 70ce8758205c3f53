#pragma once
/// @brief run_job: one measured batch run of a Job's plan, recorded as run.json.
///
/// What the CLI's `render` and the study's measured cells run (the study's
/// from C++ and from Python alike, so it is the library's). A host of the
/// Session like any other (session/session.hpp): the job's workload is the
/// step input (tasks/workload_step.hpp), the database at `job.out` a
/// CinemaSink (one image set, data.csv `image,phi,theta,FILE`), sealed with
/// run.json only after every rank succeeded, so a failed run leaves no
/// partial database behind and the one at `job.out` is never lost
/// (tasks/database_directory.hpp). run.json is what replay reads back
/// (tasks/measured_run.hpp). Throws only cinesched::Error, on every rank
/// together: of kind bad_input, before any work, if `job.out` fails
/// database_dir_problem (the message is that problem), and of its kind if
/// the run fails.
#include <cstdint>
#include <filesystem>
#include <functional>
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
#include "tasks/output_paths.hpp"

namespace cinesched {

/// What RunOptions::touch_memory mapped before the run (run.json's first_touch_*).
struct FirstTouch {
  std::uint64_t bytes = 0;  // touched and freed again
  double seconds = 0;
};

/// Maps `bytes` of this process's memory before a run (the CLI's:
/// tools/first_touch.hpp).
using TouchMemory = std::function<FirstTouch(std::uint64_t bytes)>;

struct RunOptions {
  std::string policy;        // recorded in run.json
  int threads = 0;           // 0 = cores / ranks on the node
  std::string trace_path;    // Chrome trace JSON, written by rank 0 when set
  ImageCallback on_image;    // optional: final images as they are written
  std::string subimage_dir;  // set: every rank dumps its sub-images before compositing
  bool write_images =
      true;  // false: measure only; `job.out` gets run.json but no images or data.csv
  // Called during setup with the least bytes this rank's images and scratch
  // take at once in the plan's own order (Plan::sequential_peak), so that a
  // single run's task times are those of every later time step. Pays off
  // only where the heap keeps freed memory (the CLI's process); null: none.
  TouchMemory touch_memory;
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

/// Runs `plan` for `job` on every rank of `comm` (collective). Returns the
/// run summary (run.json's content) on rank 0, an empty object elsewhere.
/// A task that fails throws cinesched::Error on every rank, and no database
/// is written (runtime/executor.hpp).
nlohmann::ordered_json run_job(const Job& job, const Plan& plan, const Comm& comm,
                               const RunOptions& options);

}  // namespace cinesched
