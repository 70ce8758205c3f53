#include <spdlog/spdlog.h>

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <optional>

#include <tbb/global_control.h>

#include "policies/plan_size.hpp"
#include "policies/policy.hpp"
#include "runtime/node_memory.hpp"
#include "session/run_job.hpp"
#include "study/policy_run.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/measured_run.hpp"
#include "tasks/resume.hpp"
#include "tools/commands.hpp"
#include "tools/first_touch.hpp"
#include "tools/job_options.hpp"
#include "tools/speedup_table.hpp"

namespace cinesched {
namespace {

// --resume for one database: true if `job.out` is complete for this job
// already (`kept` then holds its run.json on rank 0). Otherwise `job` and
// `plan` become those of the views still missing, and `resume_from` the
// killed run's staging directory that holds the others (collective; rank 0
// looks, with the output lock held).
bool resume_step(const Comm& comm, Job& job, PolicyPlan& plan, const Policy& policy,
                 std::filesystem::path& resume_from, std::optional<nlohmann::ordered_json>& kept) {
  std::string found;
  all_or_none(comm, "looking for a run to resume", [&] {
    if (comm.rank() != 0) return;
    const ResumePoint point = find_resume_point(job, job.out);
    for (const std::string& note : point.notes) spdlog::info("{}", note);
    nlohmann::json j = {{"complete", point.complete},
                        {"staged", point.staged.string()},
                        {"missing", point.missing}};
    if (point.complete) {
      std::ifstream in(job.out / "run.json");
      kept = nlohmann::ordered_json::parse(in);
    }
    found = j.dump();
  });
  const nlohmann::json point = nlohmann::json::parse(broadcast_string(comm, found));
  if (point["complete"].get<bool>()) return true;
  resume_from = point["staged"].get<std::string>();
  const Job part = job_for_views(job, point["missing"].get<std::vector<int>>());
  if (part.subset) {
    Job planned = part;
    planned.out = job.out;
    plan = policy.make_plan(planned.plan_request(comm.size()));
    plan.plan.validate();
    job = planned;
  }
  return false;
}

// The plans of `chosen`, each sized against this rank's memory before it is
// built (they are held together), and their images once built.
std::vector<PolicyPlan> sized_plans(const std::vector<const Policy*>& chosen, const Job& job,
                                    const Comm& comm, std::uint64_t memory) {
  std::vector<PolicyPlan> plans;
  const PlanRequest request = job.plan_request(comm.size());
  for (const Policy* p : chosen) {
    try {
      plans.push_back(make_plan_within(*p, request, memory / chosen.size()));
    } catch (const PlanSizeError& e) {
      throw PlanSizeError(std::string("--images: ") + e.what());
    }
    if (std::string why = plan_memory_problem(request, plans.back().plan, comm.rank(), memory);
        !why.empty())
      throw std::invalid_argument("--resolution: " + why);
  }
  return plans;
}

// What the databases of `--policy all` depend on: the images' job and the
// policies, so that a staging directory of one policy's database for the
// same `--out` is never taken for it.
std::string policies_job(const Job& job, const std::vector<const Policy*>& chosen) {
  nlohmann::json key = nlohmann::json::parse(resume_job(job));
  for (const Policy* p : chosen) key["policies"].push_back(std::string(p->name));
  return key.dump();
}

// `--policy all` writes one database, a directory of one per policy and
// speedup.csv (tasks/database_directory.hpp, the policies layout), staged
// and sealed as a whole like any database. Rank 0 holds the staging.
struct PolicySet {
  std::filesystem::path out;                // where it is sealed
  std::filesystem::path dir;                // where its databases are written, on every rank
  bool complete = false;                    // --resume: `out` holds this job's databases already
  std::unique_ptr<StagedDatabase> staging;  // rank 0
};

// Stages the policy set at `out` (collective; rank 0 holds the OutputLock
// of `out`). With --resume, a set complete for this job is kept as it is,
// and a killed run's staging of it is taken over with the databases it
// completed; inside it, each database's own leftovers are put right, as
// the run into `out` itself would.
PolicySet stage_policy_set(const Comm& comm, const std::filesystem::path& out, const Job& job,
                           const std::vector<const Policy*>& chosen, bool resume) {
  PolicySet set{.out = out, .dir = out};
  std::string dir;
  all_or_none(comm, "staging the databases", [&] {
    if (comm.rank() != 0) return;
    const std::string key = policies_job(job, chosen);
    if (resume && !sealed_job(out).empty() &&
        nlohmann::json::parse(sealed_job(out)) == nlohmann::json::parse(key)) {
      spdlog::info("'{}' already holds this job's databases", out.string());
      set.complete = true;
      dir = out.string();
      return;
    }
    const std::filesystem::path adopt =
        resume ? find_interrupted(out, key) : std::filesystem::path();
    for (const std::string& action : recover_interrupted(out, adopt)) spdlog::info("{}", action);
    set.staging = std::make_unique<StagedDatabase>(out, key, adopt);
    dir = set.staging->dir().string();
    if (!adopt.empty()) {
      spdlog::info("resuming '{}'", adopt.string());
      const std::string images_job = resume_job(job);
      for (const Policy* p : chosen) {
        const std::filesystem::path db = set.staging->dir() / (std::string(p->name) + ".cdb");
        OutputLock lock(db);  // a killed run's lock file of ours goes with it
        for (const std::string& action :
             recover_interrupted(db, find_interrupted(db, images_job))) {
          spdlog::info("{}", action);
        }
      }
    }
  });
  const std::string flag = broadcast_string(comm, set.complete ? "complete" : "staged");
  set.complete = flag == "complete";
  set.dir = broadcast_string(comm, dir);
  return set;
}

// Writes speedup.csv into the staged set and swaps it into place
// (collective).
void seal_policy_set(const Comm& comm, PolicySet& set, const std::string& speedup_csv) {
  all_or_none(comm, "sealing the databases", [&] {
    if (comm.rank() != 0) return;
    // Synced by the seal, with every file it lists.
    write_file_atomically(set.staging->dir() / "speedup.csv", speedup_csv, {.sync = Sync::later});
    set.staging->seal(SealedLayout::policies);
    set.staging.reset();
  });
}

}  // namespace

CommandRunner add_render_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "render a Cinema database under one policy or all");
  struct State {
    JobOptions job;
    std::string out = "cinema.cdb";
    int threads = 0;
    std::string trace;
    std::string dump_subimages;
    int repeat = 1;
    bool no_images = false;
    bool no_first_touch = false;
    bool resume = false;
  };
  auto state = std::make_shared<State>();
  add_job_options(*cmd, state->job, true);
  cmd->add_option("--out", state->out,
                  "database directory (with --policy all: a directory of one database per policy)")
      ->capture_default_str();
  cmd->add_option("--threads", state->threads,
                  "worker threads per rank, 1..1024, or 0 (the default): the node's cores "
                  "divided among its ranks, within each rank's core binding")
      ->check(CLI::Range(0, 1024));
  cmd->add_flag("--no-images", state->no_images,
                "measure only: render and composite everything but write no image files and no "
                "data.csv (run.json still goes to --out); the paper's timings exclude file output");
  cmd->add_flag("--no-first-touch", state->no_first_touch,
                "do not map the run's image memory during setup: the tasks of a first run then "
                "pay its page faults (for measuring what setup saves)");
  cmd->add_option("--repeat", state->repeat,
                  "run each policy this many times, as steps of one Session, and report the last, "
                  "1..100: an in situ code renders every time step, and its later steps reuse "
                  "the image memory of the earlier ones")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_flag("--resume", state->resume,
                "continue what a killed run of the same job left beside --out: keep the images "
                "it wrote (each read back and checked) and render only the others; a database "
                "already complete for this job is kept as it is");
  cmd->add_option("--trace", state->trace, "write a Chrome trace (Perfetto) JSON file here");
  cmd->add_option("--dump-subimages", state->dump_subimages,
                  "write every rank's sub-images before compositing here (OpenEXR colour/depth "
                  "or depth/scalar/normal, with a rankNNNN.json index per rank)");

  return [state](const Comm& comm) {
    const bool all = state->job.policy == "all";
    std::vector<const Policy*> chosen;
    std::vector<PolicyPlan> plans;
    Job job;
    // Everything that can be wrong with the input is found here, the same
    // way on every rank, before any file is touched.
    std::string input_problem;
    const std::uint64_t memory = memory_per_rank(comm);
    try {
      job = to_job(state->job);
      if (std::string why = cells_problem(job.cells, comm.size()); !why.empty()) {
        throw std::invalid_argument(why);
      }
      if (std::string why = cells_memory_problem(job, comm.size(), memory); !why.empty()) {
        throw std::invalid_argument(why);
      }
      if (job.measured &&
          (job.measured->ranks != comm.size() || job.measured->job.images != job.images)) {
        throw std::invalid_argument(fmt::format(
            "--costs: the run measured {} images on {} ranks; this job is {} images on {} ranks",
            job.measured->job.images, job.measured->ranks, job.images, comm.size()));
      }
      if (state->resume && state->no_images) {
        throw std::invalid_argument("--resume: with --no-images there are no images to keep");
      }
      if (state->resume && state->repeat > 1) {
        throw std::invalid_argument(
            "--resume: cannot be combined with --repeat (a measuring option; a resumed run "
            "renders only the images a killed run did not write)");
      }
      if (all) {
        for (const Policy& p : policies()) chosen.push_back(&p);
      } else {
        chosen.push_back(&find_policy(state->job.policy));
      }
      plans = sized_plans(chosen, job, comm, memory);
    } catch (const BudgetError& e) {
      input_problem = std::string("--budget: ") + e.what();
    } catch (const std::exception& e) {
      input_problem = e.what();
    }
    // --costs and mesh files are read on every rank: the ranks agree.
    if (input_problem = agreed_problem(comm, input_problem); !input_problem.empty()) {
      if (comm.rank() == 0) std::cerr << "cinesched render: " << input_problem << '\n';
      return kUsageError;
    }
    auto db_path = [&](const Policy& p) {
      return database_path(all ? std::filesystem::path(state->out) / (std::string(p.name) + ".cdb")
                               : std::filesystem::path(state->out));
    };
    std::vector<std::filesystem::path> dbs;
    for (const Policy* p : chosen) dbs.push_back(db_path(*p));
    const std::filesystem::path out = database_path(state->out);
    // --policy all: `out` is one database of its own kind, the policies'
    // databases and speedup.csv inside it.
    std::string why = all ? database_dir_problem(comm, {out}, SealedLayout::policies)
                          : database_dir_problem(comm, dbs);
    if (!why.empty()) why = "--out: " + why;
    // The same on every rank before the collective checks below.
    why = broadcast_string(comm, why);
    // A file inside a database would go when the database is sealed.
    auto inside_a_database = [&](const std::string& path) -> std::string {
      if (path_within(path, out)) {
        return "'" + path + "' is inside the database '" + out.string() +
               "', which is replaced as a whole when the run ends; choose a path outside --out";
      }
      return {};
    };
    if (why.empty() && !state->trace.empty()) {
      why = inside_a_database(state->trace);
      if (why.empty()) {
        // With --policy all each policy's trace is a new file beside it.
        why =
            all ? writable_dir_problem(comm, std::filesystem::absolute(state->trace).parent_path())
                : writable_file_problem(comm, state->trace);
      }
      if (!why.empty()) why = "--trace: " + why;
    }
    if (why.empty() && !state->dump_subimages.empty()) {
      why = inside_a_database(state->dump_subimages);
      if (why.empty()) why = writable_dir_problem(comm, state->dump_subimages);
      if (!why.empty()) why = "--dump-subimages: " + why;
    }
    // The costliest check, after the cheap ones: every rank reads the mesh
    // file at once, before any output exists, so a bad file is bad input.
    // Each rank keeps its part for every policy and repeat, instead of
    // reading the file again for each.
    std::shared_ptr<const RankGeometry> geometry;
    if (why.empty() && job.workload.kind == WorkloadKind::mesh) {
      try {
        all_or_none(comm, "reading the mesh file", [&] {
          geometry = std::make_shared<const RankGeometry>(
              workload_geometry(job.workload, job_domain(), comm.size(), job.cells, comm.rank()));
        });
      } catch (const std::exception& e) {
        why = std::string("--workload: ") + e.what();
      }
    }
    // One run per --out at a time, held until this command ends (rank 0);
    // taken last, as it makes --out's parent.
    std::optional<OutputLock> lock;
    if (why.empty() && comm.rank() == 0) {
      try {
        lock.emplace(out);
      } catch (const std::exception& e) {
        why = std::string("--out: ") + e.what();
      }
    }
    why = broadcast_string(comm, why);
    if (!why.empty()) {
      if (comm.rank() == 0) std::cerr << "cinesched render: " << why << '\n';
      return kUsageError;
    }

    // From here on a failure on one rank must end every rank, not hang them.
    try {
      std::optional<PolicySet> set;
      if (all) {
        set = stage_policy_set(comm, out, job, chosen, state->resume);
        for (std::size_t k = 0; k < chosen.size(); ++k)
          dbs[k] = set->dir / dbs[k].lexically_relative(out);
      }
      // The path a database has once sealed, for what is printed.
      auto final_path = [&](std::size_t k) {
        return set ? out / dbs[k].lexically_relative(set->dir) : dbs[k];
      };
      std::vector<nlohmann::ordered_json> runs;
      for (std::size_t k = 0; k < chosen.size(); ++k) {
        Job j = job;
        j.out = dbs[k];
        std::filesystem::path resume_from;
        if (state->resume) {
          std::optional<nlohmann::ordered_json> kept;
          if (resume_step(comm, j, plans[k], *chosen[k], resume_from, kept)) {
            // Complete already: its run.json on rank 0, an empty summary elsewhere (as run_job).
            runs.push_back(kept ? std::move(*kept) : nlohmann::ordered_json::object());
            if (comm.rank() == 0)
              std::cout << "Cinema database: " << final_path(k).string() << "  (kept)\n";
            continue;
          }
        }
        // An explicit --threads is the authority over the rank's binding (this
        // program is the library's host, and may raise oneTBB's limit); by
        // default the binding decides, as for any host: a rank bound to one
        // core runs its tasks on the calling thread.
        std::optional<tbb::global_control> asked;
        if (state->threads > 0)
          asked.emplace(tbb::global_control::max_allowed_parallelism, state->threads + 1);
        RunOptions options{
            .policy = std::string(chosen[k]->name),
            .threads = state->threads,
            // With --policy all each policy gets its own trace file.
            .trace_path = state->trace.empty() || !all
                              ? state->trace
                              : state->trace + "." + std::string(chosen[k]->name) + ".json",
            // Every policy renders the same sub-images: dump them once.
            .subimage_dir = k == 0 ? state->dump_subimages : std::string(),
            .write_images = !state->no_images,
            // tools/main.cpp keeps freed memory in the heap, so pages
            // touched in setup serve the run's images.
            .touch_memory = state->no_first_touch ? TouchMemory() : TouchMemory(touch_heap_pages),
            .extra = {},
            .log = spdlog::default_logger()};
        options.geometry = geometry;
        options.resume_from = resume_from;
        // With --policy all and no --costs, adaptive (listed last) replays its
        // candidates on what this run measured under traditional.
        runs.push_back(run_policy(comm, j, plans[k], *chosen[k], options, state->repeat,
                                  all && !runs.empty() ? &runs.front() : nullptr));
        if (comm.rank() == 0) {
          std::cout << "Cinema database: " << final_path(k).string() << "  (" << std::fixed
                    << runs.back()["total_seconds"].get<double>() << " s)\n";
        }
      }
      if (all) {
        if (!set->complete) seal_policy_set(comm, *set, comm.rank() == 0 ? speedup_csv(runs) : "");
        if (comm.rank() == 0) std::cout << '\n' << speedup_table(runs);
      }
      return 0;
    } catch (const std::invalid_argument& e) {
      // Input found wrong by a collective check inside run_job: every rank
      // throws it together, so every rank returns.
      if (comm.rank() == 0) std::cerr << "cinesched render: " << e.what() << '\n';
      return kUsageError;
    } catch (const Error& e) {
      // Every rank holds the same Error; no database was written.
      if (e.kind() == ErrorKind::bad_input) {
        if (comm.rank() == 0) std::cerr << "cinesched render: " << e.message() << '\n';
        return kUsageError;
      }
      if (comm.rank() == 0) std::cerr << "cinesched render: the run failed: " << e.what() << '\n';
      return kRunFailed;
    } catch (const std::exception& e) {
      spdlog::error("rank {}: {}", comm.rank(), error_text(e));
      spdlog::default_logger()->flush();
      comm.abort(kRunFailed);
    }
  };
}

}  // namespace cinesched
