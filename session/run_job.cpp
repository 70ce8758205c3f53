#include "session/run_job.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <optional>
#include <thread>
#include <type_traits>
#include <vector>

#include "runtime/executor.hpp"
#include "runtime/first_touch.hpp"
#include "runtime/progress.hpp"
#include "runtime/trace.hpp"
#include "session/session.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_sink.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_codecs.hpp"
#include "tasks/resume.hpp"
#include "tasks/subimage_dump.hpp"
#include "tasks/task_kinds.hpp"
#include "tasks/workload_step.hpp"

namespace cinesched {
namespace {

// Fixed-size per-rank figures, gathered to rank 0 in one MPI_Gather.
struct RankFigures {
  double setup_seconds, bvh_build_seconds, first_touch_seconds, first_touch_bytes,
      codec_load_seconds, run_seconds, render_seconds, composite_seconds, gather_seconds,
      write_seconds;
  double triangles, peak_reserved_bytes, peak_live_bytes, bytes_sent, bytes_received, threads,
      page_faults;
};

// First touches of fresh memory: on virtual machines each costs microseconds,
// so run.json reports them beside the times they inflate.
long minor_page_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

template <class T>
std::vector<T> gather_to_root(const Comm& comm, const T* mine, int count) {
  std::vector<T> all(comm.rank() == 0 ? std::size_t(count) * comm.size() : 0);
  check_mpi(MPI_Gather(mine, int(count * sizeof(T)), MPI_BYTE, all.data(), int(count * sizeof(T)),
                       MPI_BYTE, 0, comm.handle()),
            "MPI_Gather");
  return all;
}

}  // namespace

namespace {

// Why `dir` could not be created and written, or "": its nearest existing
// ancestor must be a directory this process may write in. Nothing is made
// here, so a later check that fails leaves no directory behind.
std::string local_dir_problem(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  if (dir.empty()) return "the path is empty";
  std::error_code ec;
  fs::path existing = fs::absolute(dir, ec).lexically_normal();
  while (!fs::exists(existing, ec) && existing.has_relative_path())
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec)) return "'" + existing.string() + "' is not a directory";
  if (access(existing.c_str(), W_OK) != 0) return "cannot write in '" + existing.string() + "'";
  return {};
}

}  // namespace

std::filesystem::path database_path(const std::filesystem::path& dir) {
  if (dir.empty()) return dir;
  auto path = std::filesystem::absolute(dir).lexically_normal();
  // "db.cdb/" names the directory db.cdb, not an empty name inside it.
  return path.has_filename() ? path : path.parent_path();
}

std::string writable_dir_problem(const Comm& comm, const std::filesystem::path& dir) {
  return broadcast_string(comm, comm.rank() == 0 ? local_dir_problem(dir) : std::string());
}

std::string writable_file_problem(const Comm& comm, const std::filesystem::path& file) {
  namespace fs = std::filesystem;
  std::string why;
  if (comm.rank() == 0) {
    std::error_code ec;
    const fs::file_status status = fs::status(file, ec);
    if (fs::is_directory(status)) {
      why = "'" + file.string() + "' is a directory; name a file";
    } else if (fs::exists(status)) {
      if (access(file.c_str(), W_OK) != 0) why = "cannot write '" + file.string() + "'";
    } else {
      why = local_dir_problem(fs::absolute(file, ec).parent_path());
    }
  }
  return broadcast_string(comm, why);
}

std::string database_dir_problem(const Comm& comm, const std::vector<std::filesystem::path>& dbs) {
  namespace fs = std::filesystem;
  std::string why;
  for (const fs::path& db : dbs) {
    if (comm.rank() != 0 || !why.empty()) break;
    if (db.empty()) {
      why = "the path is empty";
      break;
    }
    why = local_dir_problem(fs::absolute(db).parent_path());
    if (why.empty()) why = database_replace_problem(fs::absolute(db));
  }
  return broadcast_string(comm, why);
}

nlohmann::ordered_json run_job(const Job& job, const Plan& plan, const Comm& comm,
                               const RunOptions& options) {
  const int rank = comm.rank();
  const double t0 = MPI_Wtime();
  const Logger log = or_silent(options.log);
  const std::filesystem::path out = database_path(job.out);
  if (!job.out.empty()) {
    // Checked before the sink locks and stages (and checks again under the lock).
    if (std::string why = database_dir_problem(comm, {out}); !why.empty())
      throw std::invalid_argument("output directory: " + why);
  }
  // The CLI is a host of the Session like any other: the job's workload is
  // a producer of the step input, the database a sink.
  TraceRecorder trace;
  std::size_t my_tasks = 0;
  for (const Task& t : plan.tasks()) my_tasks += t.runs_on(rank);
  if (options.warm_steps < 0 || (options.warm_steps > 0 && !options.resume_from.empty())) {
    throw std::invalid_argument("run_job: warm_steps must be >= 0, and 0 when resuming");
  }
  ProgressLogger progress(my_tasks * std::size_t(1 + options.warm_steps),
                          options.policy.empty() ? "run" : options.policy, log);
  std::vector<Observer*> observers{&trace};
  if (rank == 0) observers.push_back(&progress);  // progress of long runs, from rank 0 only
  observers.insert(observers.end(), options.observers.begin(), options.observers.end());
  std::mutex subimages_mutex;
  nlohmann::json subimages = nlohmann::json::array();  // this rank's dump index
  auto dump_subimage = [&](int view, const Image& image) {
    auto entry = write_subimage(options.subimage_dir, rank, image, view);
    std::lock_guard lock(subimages_mutex);
    subimages.push_back(std::move(entry));
  };
  Session session(comm.handle(), {.threads = options.threads,
                                  .budget_bytes = job.budget_bytes,
                                  .compositor = job.compositor,
                                  .log = log,
                                  .observers = observers,
                                  .on_subimage = options.subimage_dir.empty()
                                                     ? std::function<void(int, const Image&)>()
                                                     : dump_subimage});
  // What replay needs to tell a task's work from its time on a shared core.
  const int ranks_on_node = comm.ranks_on_node();
  const double cores_per_rank =
      double(std::max(1u, std::thread::hardware_concurrency())) / ranks_on_node;
  const double bvh_start = MPI_Wtime();
  // Together: a rank that cannot build its part (memory, an unreadable mesh)
  // fails every rank here, before anything runs.
  std::optional<WorkloadStep> input;
  all_or_none(comm, "building the workload",
              [&] { input.emplace(job, rank, comm.size(), options.geometry); });
  // Every image over one range, reduced once before anything renders.
  if (job.type == ImageType::static_color)
    input->set_colouring(job_colouring(job.colouring, input->step().mesh, comm));
  const ScalarColouring colouring = input->step().colouring;
  std::shared_ptr<CinemaSink> database;
  if (!job.out.empty()) {
    CinemaSinkOptions sink{.layout = CinemaSinkOptions::Layout::one_image_set,
                           .write_images = options.write_images,
                           .seal_at_end_of_step = false,
                           .job = resume_job(job)};
    if (job.subset || !options.resume_from.empty()) {
      sink.resume = {.staged = options.resume_from, .all_views = input->camera_set()};
      for (int i = 0; i < job.images; ++i) sink.resume->view_numbers.push_back(job.view_number(i));
    }
    database = std::make_shared<CinemaSink>(out, std::move(sink));
    session.add_sink(database);
  }
  if (options.on_image) {
    session.add_sink(callback_sink(
        [&](const ImageEvent& e) { options.on_image(job.view_number(e.view), e.image); }));
  }
  session.prepare(input->step(), plan);
  const double bvh_build = MPI_Wtime() - bvh_start;
  // A rank that writes OpenEXR files loads the codecs now, not in its first
  // write task (tasks/image_codecs.hpp): a third of a second, once. PNG needs
  // none of it.
  const double codec_start = MPI_Wtime();
  bool writes = database && options.write_images && job.type != ImageType::static_color;
  if (writes) {
    writes = false;
    for (const Task& t : plan.tasks())
      writes = writes || (t.kind == kinds::write && t.rank == rank);
  }
  all_or_none(comm, "loading the image codecs", [&] {
    if (writes) image_codecs();
  });
  const double codec_load = MPI_Wtime() - codec_start;
  // The least this rank's images and scratch take at once in the plan's own
  // order: what every run of this plan holds, and what admission may exceed
  // only when a budget or unlimited memory lets renders run ahead.
  const FirstTouch touched =
      options.touch_memory_first ? touch_heap_pages(plan.sequential_peak(rank)) : FirstTouch{};
  const double setup = MPI_Wtime() - t0;

  // Threads that run tasks: the workers, or the calling thread alone on a
  // rank that oneTBB allows no worker (bound to one core).
  const int task_threads = std::max(1, session.threads());
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  if (rank == 0 && ranks_on_node > cores) {
    log->warn(
        "{} ranks share this node's {} cores: waiting ranks spin, so the times measured "
        "here overstate what the same job takes with a core per rank",
        ranks_on_node, cores);
  }
  if (rank == 0) {
    log->info("running {} tasks ({} images, {} ranks, {} threads per rank{})", plan.tasks().size(),
              job.images, comm.size(), task_threads,
              session.threads() == 0 ? ": the calling thread" : "");
  }
  StepInput step = input->step();
  step.geometry_changed = false;  // prepare() built this step's BVH
  // Embree copied the triangles: hold them once, not twice, while the run goes.
  step.mesh = {};
  input.reset();
  for (int k = 0; k < options.warm_steps; ++k) {
    session.render(step, plan);
    trace.clear();
    std::lock_guard lock(subimages_mutex);
    subimages = nlohmann::json::array();  // the last step dumps the same files again
  }
  const long faults_before = minor_page_faults();
  const StepReport report = session.render(step, plan);
  const long faults = minor_page_faults() - faults_before;
  const RankStepFigures& local = report.local;
  if (!options.subimage_dir.empty()) {
    all_or_none(comm, "writing the sub-image index",
                [&] { write_subimage_index(options.subimage_dir, rank, subimages); });
  }

  RankFigures mine{setup,
                   bvh_build,
                   touched.seconds,
                   double(touched.bytes),
                   codec_load,
                   local.run_seconds,
                   local.render_seconds,
                   local.composite_seconds,
                   local.gather_seconds,
                   local.write_seconds,
                   double(local.triangles),
                   double(local.peak_reserved_bytes),
                   double(local.peak_live_bytes),
                   double(local.bytes_sent),
                   double(local.bytes_received),
                   double(task_threads),
                   double(faults)};
  std::vector<double> render_costs(job.images, 0.0);
  for (const TaskRecord& r : trace.records()) {
    if (r.kind == kinds::render) render_costs.at(r.args.at(0)) = r.seconds();
  }
  auto figures = gather_to_root(comm, &mine, 1);
  auto costs = gather_to_root(comm, render_costs.data(), job.images);
  auto active = gather_to_root(comm, local.active_pixels.data(), job.images);
  auto written = gather_to_root(comm, local.written_pixels.data(), job.images);
  auto written_first = gather_to_root(comm, local.written_first.data(), job.images);

  nlohmann::ordered_json run;
  all_or_none(comm, "summarising the run", [&] {
    if (rank != 0) return;
    auto max_of = [&](double RankFigures::*field) {
      double m = 0;
      for (const RankFigures& f : figures) m = std::max(m, f.*field);
      return m;
    };
    run["policy"] = options.policy;
    run["ranks"] = comm.size();
    run["images"] = job.images;
    if (job.subset) {
      // A resumed run: the timings above and below are of the views it rendered.
      run["resume"] = {{"database_images", job.camera_set_size()},
                       {"images_kept", job.camera_set_size() - job.images},
                       {"views_rendered", job.subset->numbers}};
    }
    run["image_type"] = std::string(to_string(job.type));
    run["resolution"] = fmt::format("{}x{}", job.width, job.height);
    run["width"] = job.width;
    run["height"] = job.height;
    run["workload"] = to_string(job.workload);
    if (job.type == ImageType::static_color) {
      run["colour_map"] = colouring.enabled ? std::string(to_string(colouring.map)) : "flat";
      if (colouring.enabled) run["scalar_range"] = {colouring.lo, colouring.hi};
    }
    run["camera"] = std::string(to_string(job.camera));
    run["cells"] = job.cells;
    run["compositor"] = std::string(to_string(job.compositor.algorithm));
    run["threads_per_rank"] = int(figures[0].threads);
    run["tasks_on_calling_thread"] = session.threads() == 0;
    run["ranks_per_node"] = ranks_on_node;
    run["cores_per_rank"] = cores_per_rank;
    run["images_written"] = options.write_images;
    run["budget_bytes"] = job.budget_bytes == kUnlimitedBytes
                              ? nlohmann::ordered_json("unlimited")
                              : nlohmann::ordered_json(job.budget_bytes);
    // total = the executor's wall time on the slowest rank; the BVH build
    // before it is setup_seconds. Phase times are busy time summed over a
    // rank's tasks, max over ranks, as in the paper's equations.
    run["total_seconds"] = max_of(&RankFigures::run_seconds);
    // One-time costs, outside total_seconds: what only a run's first time
    // step pays (the BVH, and mapping the image memory for the first time).
    run["setup_seconds"] = max_of(&RankFigures::setup_seconds);
    run["bvh_build_seconds"] = max_of(&RankFigures::bvh_build_seconds);
    run["first_touch_seconds"] = max_of(&RankFigures::first_touch_seconds);
    run["codec_load_seconds"] = max_of(&RankFigures::codec_load_seconds);
    run["first_touch_bytes"] = std::uint64_t(max_of(&RankFigures::first_touch_bytes));
    // Page faults inside the run: near zero when setup mapped what the run
    // uses, so the task times above are steady state from the first image.
    run["run_minor_page_faults"] = std::uint64_t(max_of(&RankFigures::page_faults));
    run["render_seconds"] = max_of(&RankFigures::render_seconds);
    run["composite_seconds"] = max_of(&RankFigures::composite_seconds);
    run["gather_seconds"] = max_of(&RankFigures::gather_seconds);
    run["write_seconds"] = max_of(&RankFigures::write_seconds);
    // Reserved: what admission set aside (with an unlimited budget, admission
    // runs ahead of execution). Live: what the images really held at most.
    run["peak_reserved_bytes"] = std::uint64_t(max_of(&RankFigures::peak_reserved_bytes));
    run["peak_live_bytes"] = std::uint64_t(max_of(&RankFigures::peak_live_bytes));
    // Sum over images of the slowest rank per image: the render term of the
    // paper's equation 1, against max over ranks of the sum (equations 2-4).
    double sum_of_max = 0;
    for (int i = 0; i < job.images; ++i) {
      double m = 0;
      for (int p = 0; p < comm.size(); ++p) m = std::max(m, costs[std::size_t(p) * job.images + i]);
      sum_of_max += m;
    }
    run["render_sum_of_max_seconds"] = sum_of_max;
    // The workload's imbalance at this rank count, a property of how the
    // scene is split: the paper's imbalanced workload has geometry on 224 of
    // its 512 ranks.
    double most = 0, total = 0;
    int with = 0;
    for (const RankFigures& f : figures) {
      most = std::max(most, f.triangles);
      total += f.triangles;
      with += f.triangles > 0;
    }
    run["geometry"] = {{"max_over_mean_triangles", total > 0 ? most / (total / comm.size()) : 0.0},
                       {"ranks_with_geometry", with},
                       {"share_of_ranks_with_geometry", double(with) / comm.size()}};
    auto& per_rank = run["per_rank"] = nlohmann::ordered_json::array();
    // Rank p's values of one gathered per-image array.
    auto of_rank = [&](const auto& all, int p) {
      using T = typename std::decay_t<decltype(all)>::value_type;
      return std::vector<T>(all.begin() + std::ptrdiff_t(p) * job.images,
                            all.begin() + std::ptrdiff_t(p + 1) * job.images);
    };
    for (int p = 0; p < comm.size(); ++p) {
      const RankFigures& f = figures[p];
      per_rank.push_back({{"rank", p},
                          {"render_seconds", f.render_seconds},
                          {"composite_seconds", f.composite_seconds},
                          {"gather_seconds", f.gather_seconds},
                          {"write_seconds", f.write_seconds},
                          {"run_seconds", f.run_seconds},
                          {"triangles", std::uint64_t(f.triangles)},
                          {"peak_reserved_bytes", std::uint64_t(f.peak_reserved_bytes)},
                          {"peak_live_bytes", std::uint64_t(f.peak_live_bytes)},
                          {"bytes_sent", std::uint64_t(f.bytes_sent)},
                          {"bytes_received", std::uint64_t(f.bytes_received)},
                          {"minor_page_faults", std::uint64_t(f.page_faults)},
                          {"render_costs", of_rank(costs, p)},
                          {"active_pixels", of_rank(active, p)},
                          {"written_pixels", of_rank(written, p)},
                          {"written_first", of_rank(written_first, p)}});
    }
    for (auto& [key, value] : options.extra.items()) run[key] = value;
  });
  // The trace carries the run's summary, so that it can be replayed alone.
  if (!options.trace_path.empty()) {
    all_or_none(comm, "writing the trace",
                [&] { trace.write_chrome_trace(comm, options.trace_path, run.dump()); });
  }
  // The database is sealed with run.json in it; if that fails, every rank hears of it.
  if (database) database->seal(comm, {{"run.json", run.dump(2) + "\n"}}, log);
  return run;
}

}  // namespace cinesched
