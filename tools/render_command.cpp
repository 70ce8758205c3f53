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
#include "tools/policy_set.hpp"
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
  // Planned alike on every rank from rank 0's answer; agreed all the same,
  // so that a refusal is an Error on every rank.
  all_or_none(comm, "planning the views still missing", [&] {
    const Job part = job_for_views(job, point["missing"].get<std::vector<int>>());
    if (part.subset) {
      Job planned = part;
      planned.out = job.out;
      plan = policy.make_plan(planned.plan_request(comm.size()));
      plan.plan.validate();
      job = planned;
    }
  });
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

// The flags as typed.
struct RenderFlags {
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

void add_render_flags(CLI::App& cmd, RenderFlags& flags) {
  add_job_options(cmd, flags.job, true);
  cmd.add_option("--out", flags.out,
                 "database directory (with --policy all: a directory of one database per policy)")
      ->capture_default_str();
  cmd.add_option("--threads", flags.threads,
                 "worker threads per rank, 1..1024, or 0 (the default): the node's cores "
                 "divided among its ranks, within each rank's core binding")
      ->check(CLI::Range(0, 1024));
  cmd.add_flag("--no-images", flags.no_images,
               "measure only: render and composite everything but write no image files and no "
               "data.csv (run.json still goes to --out); the paper's timings exclude file output");
  cmd.add_flag("--no-first-touch", flags.no_first_touch,
               "do not map the run's image memory during setup: the tasks of a first run then "
               "pay its page faults (for measuring what setup saves)");
  cmd.add_option("--repeat", flags.repeat,
                 "run each policy this many times, as steps of one Session, and report the last, "
                 "1..100: an in situ code renders every time step, and its later steps reuse "
                 "the image memory of the earlier ones")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd.add_flag("--resume", flags.resume,
               "continue what a killed run of the same job left beside --out: keep the images "
               "it wrote (each read back and checked) and render only the others; a database "
               "already complete for this job is kept as it is");
  cmd.add_option("--trace", flags.trace, "write a Chrome trace (Perfetto) JSON file here");
  cmd.add_option("--dump-subimages", flags.dump_subimages,
                 "write every rank's sub-images before compositing here (OpenEXR colour/depth "
                 "or depth/scalar/normal, with a rankNNNN.json index per rank)");
}

// What render runs: the job, and each policy with its plan.
struct RenderJob {
  Job job;
  bool all = false;  // --policy all
  std::vector<const Policy*> policies;
  std::vector<PolicyPlan> plans;  // policies[k]'s
  std::string problem;            // why the flags cannot run, the same on every rank, or ""
};

// Throws std::invalid_argument naming the flag for a job this run cannot
// take on `ranks` ranks of `memory` bytes each.
void check_job(const Job& job, const RenderFlags& flags, int ranks, std::uint64_t memory) {
  if (std::string why = cells_problem(job.cells, ranks); !why.empty()) {
    throw std::invalid_argument(why);
  }
  if (std::string why = cells_memory_problem(job, ranks, memory); !why.empty()) {
    throw std::invalid_argument(why);
  }
  if (job.measured && (job.measured->ranks != ranks || job.measured->job.images != job.images)) {
    throw std::invalid_argument(fmt::format(
        "--costs: the run measured {} images on {} ranks; this job is {} images on {} ranks",
        job.measured->job.images, job.measured->ranks, job.images, ranks));
  }
  if (flags.resume && flags.no_images) {
    throw std::invalid_argument("--resume: with --no-images there are no images to keep");
  }
  if (flags.resume && flags.repeat > 1) {
    throw std::invalid_argument(
        "--resume: cannot be combined with --repeat (a measuring option; a resumed run "
        "renders only the images a killed run did not write)");
  }
}

// --policy's policy, or every policy for "all" (adaptive last).
std::vector<const Policy*> chosen_policies(const std::string& name) {
  std::vector<const Policy*> chosen;
  if (name == "all") {
    for (const Policy& p : policies()) chosen.push_back(&p);
  } else {
    chosen.push_back(&find_policy(name));
  }
  return chosen;
}

// Everything that can be wrong with the input is found here, the same way
// on every rank, before any file is touched (collective).
RenderJob checked_job(const Comm& comm, const RenderFlags& flags) {
  RenderJob r{.all = flags.job.policy == "all"};
  const std::uint64_t memory = memory_per_rank(comm);
  try {
    r.job = to_job(flags.job);
    check_job(r.job, flags, comm.size(), memory);
    r.policies = chosen_policies(flags.job.policy);
    r.plans = sized_plans(r.policies, r.job, comm, memory);
  } catch (const BudgetError& e) {
    r.problem = std::string("--budget: ") + e.what();
  } catch (const std::exception& e) {
    r.problem = e.what();
  }
  // --costs and mesh files are read on every rank: the ranks agree.
  r.problem = agreed_problem(comm, r.problem);
  return r;
}

// Where the run writes, and what it reads once for all its policies.
struct RenderOutputs {
  std::filesystem::path out;                     // --out
  std::vector<std::filesystem::path> databases;  // policies[k]'s
  // A mesh workload's part on this rank, for every policy and repeat.
  std::shared_ptr<const RankGeometry> geometry;
  // One run per --out at a time, held until this command ends (rank 0).
  std::unique_ptr<OutputLock> lock;
  std::string problem;  // why they cannot be written, the same on every rank, or ""
};

// Why `path` would go when the database `out` is sealed, or "".
std::string inside_database_problem(const std::string& path, const std::filesystem::path& out) {
  if (path_within(path, out)) {
    return "'" + path + "' is inside the database '" + out.string() +
           "', which is replaced as a whole when the run ends; choose a path outside --out";
  }
  return {};
}

// Why --trace cannot be written, or "" (collective).
std::string trace_problem(const Comm& comm, const RenderFlags& flags, bool all,
                          const std::filesystem::path& out) {
  if (flags.trace.empty()) return {};
  std::string why = inside_database_problem(flags.trace, out);
  if (why.empty()) {
    // With --policy all each policy's trace is a new file beside it.
    why = all ? writable_dir_problem(comm, std::filesystem::absolute(flags.trace).parent_path())
              : writable_file_problem(comm, flags.trace);
  }
  return why.empty() ? why : "--trace: " + why;
}

// Why --dump-subimages cannot be written, or "" (collective).
std::string dump_problem(const Comm& comm, const RenderFlags& flags,
                         const std::filesystem::path& out) {
  if (flags.dump_subimages.empty()) return {};
  std::string why = inside_database_problem(flags.dump_subimages, out);
  if (why.empty()) why = writable_dir_problem(comm, flags.dump_subimages);
  return why.empty() ? why : "--dump-subimages: " + why;
}

// This rank's part of a mesh workload, read on every rank at once
// (collective).
std::shared_ptr<const RankGeometry> mesh_geometry(const Comm& comm, const Job& job) {
  std::shared_ptr<const RankGeometry> geometry;
  all_or_none(comm, "reading the mesh file", [&] {
    geometry = std::make_shared<const RankGeometry>(
        workload_geometry(job.workload, job_domain(), comm.size(), job.cells, comm.rank()));
  });
  return geometry;
}

// The outputs checked, the mesh read and --out locked, before any output
// exists (collective).
RenderOutputs claimed_outputs(const Comm& comm, const RenderFlags& flags, const RenderJob& job) {
  RenderOutputs o{.out = database_path(flags.out)};
  for (const Policy* p : job.policies) {
    o.databases.push_back(
        database_path(job.all ? std::filesystem::path(flags.out) / (std::string(p->name) + ".cdb")
                              : std::filesystem::path(flags.out)));
  }
  // --policy all: `out` is one database of its own kind, the policies'
  // databases and speedup.csv inside it.
  std::string why = job.all ? database_dir_problem(comm, {o.out}, SealedLayout::policies)
                            : database_dir_problem(comm, o.databases);
  if (!why.empty()) why = "--out: " + why;
  // The same on every rank before the collective checks below.
  why = broadcast_string(comm, why);
  if (why.empty()) why = trace_problem(comm, flags, job.all, o.out);
  if (why.empty()) why = dump_problem(comm, flags, o.out);
  // The costliest check, after the cheap ones: a bad mesh file is bad input.
  if (why.empty() && job.job.workload.kind == WorkloadKind::mesh) {
    try {
      o.geometry = mesh_geometry(comm, job.job);
    } catch (const std::exception& e) {
      why = std::string("--workload: ") + e.what();
    }
  }
  // Taken last, as it makes --out's parent.
  if (why.empty() && comm.rank() == 0) {
    try {
      o.lock = std::make_unique<OutputLock>(o.out);
    } catch (const std::exception& e) {
      why = std::string("--out: ") + e.what();
    }
  }
  o.problem = broadcast_string(comm, why);
  return o;
}

// How policy k of `job` runs into `db`.
RunOptions run_options(const RenderFlags& flags, const RenderJob& job, std::size_t k,
                       const RenderOutputs& outputs, const std::filesystem::path& resume_from) {
  const std::string name(job.policies[k]->name);
  RunOptions options{
      .policy = name,
      .threads = flags.threads,
      // With --policy all each policy gets its own trace file.
      .trace_path =
          flags.trace.empty() || !job.all ? flags.trace : flags.trace + "." + name + ".json",
      // Every policy renders the same sub-images: dump them once.
      .subimage_dir = k == 0 ? flags.dump_subimages : std::string(),
      .write_images = !flags.no_images,
      // tools/main.cpp keeps freed memory in the heap, so pages
      // touched in setup serve the run's images.
      .touch_memory = flags.no_first_touch ? TouchMemory() : TouchMemory(touch_heap_pages),
      .extra = {},
      .log = spdlog::default_logger()};
  options.geometry = outputs.geometry;
  options.resume_from = resume_from;
  return options;
}

// Policy k's database, rendered (or with --resume kept, or continued), and
// its line printed with `shown` as its path; returns its run.json on rank 0,
// an empty summary elsewhere (collective). `baseline`: the run an adaptive
// policy learns from, or null.
nlohmann::ordered_json render_database(const Comm& comm, const RenderFlags& flags, RenderJob& job,
                                       std::size_t k, const RenderOutputs& outputs,
                                       const std::filesystem::path& shown,
                                       const nlohmann::ordered_json* baseline) {
  Job j = job.job;
  j.out = outputs.databases[k];
  std::filesystem::path resume_from;
  if (flags.resume) {
    std::optional<nlohmann::ordered_json> kept;
    if (resume_step(comm, j, job.plans[k], *job.policies[k], resume_from, kept)) {
      if (comm.rank() == 0) std::cout << "Cinema database: " << shown.string() << "  (kept)\n";
      // Complete already: its run.json on rank 0, an empty summary elsewhere (as run_job).
      return kept ? std::move(*kept) : nlohmann::ordered_json::object();
    }
  }
  // An explicit --threads is the authority over the rank's binding (this
  // program is the library's host, and may raise oneTBB's limit); by
  // default the binding decides, as for any host: a rank bound to one
  // core runs its tasks on the calling thread.
  std::optional<tbb::global_control> asked;
  if (flags.threads > 0)
    asked.emplace(tbb::global_control::max_allowed_parallelism, flags.threads + 1);
  nlohmann::ordered_json run =
      run_policy(comm, j, job.plans[k], *job.policies[k],
                 run_options(flags, job, k, outputs, resume_from), flags.repeat, baseline);
  if (comm.rank() == 0) {
    std::cout << "Cinema database: " << shown.string() << "  (" << std::fixed
              << run["total_seconds"].get<double>() << " s)\n";
  }
  return run;
}

// Renders every policy's database, and with --policy all seals them as one
// and prints the speed-up table (collective). Returns the exit code.
int render_databases(const Comm& comm, const RenderFlags& flags, RenderJob& job,
                     RenderOutputs& outputs) {
  // From here on a failure on one rank must end every rank, not hang them.
  try {
    std::optional<PolicySet> set;
    if (job.all) {
      set = stage_policy_set(comm, outputs.out, job.job, job.policies, flags.resume);
      for (std::filesystem::path& db : outputs.databases)
        db = set->dir / db.lexically_relative(outputs.out);
    }
    std::vector<nlohmann::ordered_json> runs;
    for (std::size_t k = 0; k < job.policies.size(); ++k) {
      // The path a database has once sealed, for what is printed.
      const std::filesystem::path shown =
          set ? outputs.out / outputs.databases[k].lexically_relative(set->dir)
              : outputs.databases[k];
      // With --policy all and no --costs, adaptive (listed last) replays its
      // candidates on what this run measured under traditional.
      runs.push_back(render_database(comm, flags, job, k, outputs, shown,
                                     job.all && !runs.empty() ? &runs.front() : nullptr));
    }
    if (job.all) {
      if (!set->complete) seal_policy_set(comm, *set, comm.rank() == 0 ? speedup_csv(runs) : "");
      if (comm.rank() == 0) std::cout << '\n' << speedup_table(runs);
    }
    return 0;
  } catch (const Error& e) {
    // Every rank holds the same Error (each step above throws no other
    // exception on every rank together); no database was written.
    if (e.kind() == ErrorKind::bad_input) {
      if (comm.rank() == 0) std::cerr << "cinesched render: " << e.message() << '\n';
      return kUsageError;
    }
    if (comm.rank() == 0) std::cerr << "cinesched render: the run failed: " << e.what() << '\n';
    return kRunFailed;
  } catch (const std::exception& e) {
    // Not agreed: the other ranks may be inside a collective.
    spdlog::error("rank {}: {}", comm.rank(), error_text(e));
    spdlog::default_logger()->flush();
    comm.abort(kRunFailed);
  }
}

// Says on rank 0 why the input was refused; returns the exit code.
int refused(const Comm& comm, const std::string& problem) {
  if (comm.rank() == 0) std::cerr << "cinesched render: " << problem << '\n';
  return kUsageError;
}

}  // namespace

CommandRunner add_render_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "render a Cinema database under one policy or all");
  auto flags = std::make_shared<RenderFlags>();
  add_render_flags(*cmd, *flags);
  return [flags](const Comm& comm) {
    RenderJob job = checked_job(comm, *flags);
    if (!job.problem.empty()) return refused(comm, job.problem);
    RenderOutputs outputs = claimed_outputs(comm, *flags, job);
    if (!outputs.problem.empty()) return refused(comm, outputs.problem);
    return render_databases(comm, *flags, job, outputs);
  };
}

}  // namespace cinesched
