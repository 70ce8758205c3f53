#include "session/run_job.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <mutex>
#include <optional>
#include <vector>

#include "runtime/executor.hpp"
#include "runtime/progress.hpp"
#include "runtime/trace.hpp"
#include "session/session.hpp"
#include "session/view_figures.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_sink.hpp"
#include "tasks/database_directory.hpp"
#include "tasks/image_codecs.hpp"
#include "tasks/measured_run.hpp"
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
      write_seconds, composite_wait_seconds;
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

// What a run may be asked: checked on every rank before any work.
void check_run(const Job& job, const std::filesystem::path& out, const Comm& comm,
               const RunOptions& options) {
  if (!job.out.empty()) {
    // Checked before the sink locks and stages (and checks again under the lock).
    if (std::string why = database_dir_problem(comm, {out}); !why.empty())
      throw std::invalid_argument("output directory: " + why);
  }
  if (options.warm_steps < 0 || (options.warm_steps > 0 && !options.resume_from.empty())) {
    throw std::invalid_argument("run_job: warm_steps must be >= 0, and 0 when resuming");
  }
}

std::size_t tasks_on(const Plan& plan, int rank) {
  std::size_t n = 0;
  for (const Task& t : plan.tasks()) n += t.runs_on(rank);
  return n;
}

// The executor's observers: the trace (whose render records are run.json's
// per-view costs), progress of long runs from rank 0 only, the caller's.
std::vector<Observer*> run_observers(TraceRecorder& trace, ProgressLogger& progress, int rank,
                                     const RunOptions& options) {
  std::vector<Observer*> observers{&trace};
  if (rank == 0) observers.push_back(&progress);
  observers.insert(observers.end(), options.observers.begin(), options.observers.end());
  return observers;
}

// This rank's sub-images, dumped as the Session hands them over, and their index.
class SubimageIndex {
 public:
  SubimageIndex(std::string dir, int rank) : dir_(std::move(dir)), rank_(rank) {}

  // The Session's on_subimage: empty when nothing is dumped.
  std::function<void(int, const Image&)> callback() {
    if (dir_.empty()) return {};
    return [this](int view, const Image& image) {
      auto entry = write_subimage(dir_, rank_, image, view);
      std::lock_guard lock(mutex_);
      entries_.push_back(std::move(entry));
    };
  }

  // A warm-up step's dumps are written again by the next step.
  void restart() {
    std::lock_guard lock(mutex_);
    entries_ = nlohmann::json::array();
  }

  // Collective.
  void write_index(const Comm& comm) {
    if (dir_.empty()) return;
    all_or_none(comm, "writing the sub-image index",
                [&] { write_subimage_index(dir_, rank_, entries_); });
  }

 private:
  std::string dir_;
  int rank_;
  std::mutex mutex_;
  nlohmann::json entries_ = nlohmann::json::array();
};

// Builds this rank's part of the job into `input`, coloured over every
// rank's scalar range (collective). Together: a rank that cannot build its part (memory, an
// unreadable mesh) fails every rank here, before anything runs.
void build_workload(std::optional<WorkloadStep>& input, const Job& job, const Comm& comm,
                    const RunOptions& options) {
  all_or_none(comm, "building the workload",
              [&] { input.emplace(job, comm.rank(), comm.size(), options.geometry); });
  // Every image over one range, reduced once before anything renders.
  if (job.type == ImageType::static_color)
    input->set_colouring(job_colouring(job.colouring, input->step().mesh, comm));
}

// The job's database at `out`: one image set, continued when resuming.
std::shared_ptr<CinemaSink> open_database(const Comm& comm, const Job& job,
                                          const RunOptions& options,
                                          const std::filesystem::path& out,
                                          const WorkloadStep& input) {
  CinemaSinkOptions sink{.layout = CinemaSinkOptions::Layout::one_image_set,
                         .write_images = options.write_images,
                         .seal_at_end_of_step = false,
                         // Rank 0 stages the database (and hashes a mesh file once).
                         .job = comm.rank() == 0 ? resume_job(job) : std::string()};
  if (job.subset || !options.resume_from.empty()) {
    sink.resume = {.staged = options.resume_from, .all_views = input.camera_set()};
    for (int i = 0; i < job.images; ++i) sink.resume->view_numbers.push_back(job.view_number(i));
  }
  return std::make_shared<CinemaSink>(out, std::move(sink));
}

// A rank that writes image files loads the codecs now, not in its first
// write task (tasks/image_codecs.hpp): a third of a second, once. Returns
// the seconds it took (collective).
double load_codecs(const Comm& comm, const Plan& plan, bool writes_images) {
  const double start = MPI_Wtime();
  bool writes = false;
  if (writes_images) {
    for (const Task& t : plan.tasks())
      writes = writes || (t.kind == kinds::write && t.rank == comm.rank());
  }
  all_or_none(comm, "loading the image codecs", [&] {
    if (writes) image_codecs();
  });
  return MPI_Wtime() - start;
}

void log_run_start(const Logger& log, const Comm& comm, const Plan& plan, const Job& job,
                   const Session& session, int task_threads, int ranks_on_node) {
  if (comm.rank() != 0) return;
  const int cores = node_cores();
  if (ranks_on_node > cores) {
    log->warn(
        "{} ranks share this node's {} cores: waiting ranks spin, so the times measured "
        "here overstate what the same job takes with a core per rank",
        ranks_on_node, cores);
  }
  log->info("running {} tasks ({} images, {} ranks, {} threads per rank{})", plan.tasks().size(),
            job.images, comm.size(), task_threads,
            session.threads() == 0 ? ": the calling thread" : "");
}

// The step the Session renders again and again: prepare() built its BVH,
// and Embree copied the triangles, so they are held once, not twice, while
// the run goes.
StepInput steady_step(std::optional<WorkloadStep>& input) {
  StepInput step = input->step();
  step.geometry_changed = false;
  step.mesh = {};
  input.reset();
  return step;
}

// This rank's render seconds of each image, from the trace.
std::vector<double> render_costs_of(const TraceRecorder& trace, int images) {
  std::vector<double> costs(images, 0.0);
  for (const TaskRecord& r : trace.records()) {
    if (r.kind == kinds::render) costs.at(r.args.at(0)) = r.seconds();
  }
  return costs;
}

// What rank 0 holds at the end of a run: run.json's content, gathered.
struct RunRecord {
  const Job& job;
  const RunOptions& options;
  int ranks = 0;
  ScalarColouring colouring;
  bool tasks_on_calling_thread = false;
  int ranks_on_node = 0;
  double cores_per_rank = 0;
  std::vector<RankFigures> figures;  // [rank]
  ViewFigures views;                 // every rank's, rank-major
  CompositeCalls calls;              // the same on every rank

  double max_of(double RankFigures::*field) const {
    double m = 0;
    for (const RankFigures& f : figures) m = std::max(m, f.*field);
    return m;
  }
  // Rank p's values of one gathered per-image array.
  template <class T>
  std::vector<T> of_rank(const std::vector<T>& all, int p) const {
    return std::vector<T>(all.begin() + std::ptrdiff_t(p) * job.images,
                          all.begin() + std::ptrdiff_t(p + 1) * job.images);
  }
};

// The job: what was rendered, of which scene, how.
void describe_job(nlohmann::ordered_json& run, const RunRecord& r) {
  const Job& job = r.job;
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
    run["colour_map"] = r.colouring.enabled ? std::string(to_string(r.colouring.map)) : "flat";
    if (r.colouring.enabled) run["scalar_range"] = {r.colouring.lo, r.colouring.hi};
  }
  run["camera"] = std::string(to_string(job.camera));
  run["cells"] = job.cells;
  run["compositor"] = std::string(to_string(job.compositor.algorithm));
  run["composite_transport"] = std::string(to_string(job.compositor.transport));
  // What the composites took: auto falls back to messages per call where
  // it cannot composite in place.
  run["composite_transport_used"] = r.calls.used();
  run["composite_transport_calls"] = {{"composites_in_place", r.calls.composites_in_place},
                                      {"composites_as_messages", r.calls.composites_as_messages},
                                      {"gathers_in_place", r.calls.gathers_in_place},
                                      {"gathers_as_messages", r.calls.gathers_as_messages}};
}

// Who ran the tasks, on what share of the node, under which budget.
void describe_machine(nlohmann::ordered_json& run, const RunRecord& r) {
  run["threads_per_rank"] = int(r.figures[0].threads);
  run["tasks_on_calling_thread"] = r.tasks_on_calling_thread;
  run["ranks_per_node"] = r.ranks_on_node;
  run["cores_per_rank"] = r.cores_per_rank;
  run["images_written"] = r.options.write_images;
  run["budget_bytes"] = r.job.budget_bytes == kUnlimitedBytes
                            ? nlohmann::ordered_json("unlimited")
                            : nlohmann::ordered_json(r.job.budget_bytes);
}

// The times and bytes, max over ranks.
void describe_times(nlohmann::ordered_json& run, const RunRecord& r) {
  // total = the executor's wall time on the slowest rank; the BVH build
  // before it is setup_seconds. Phase times are busy time summed over a
  // rank's tasks, max over ranks, as in the paper's equations.
  run["total_seconds"] = r.max_of(&RankFigures::run_seconds);
  // One-time costs, outside total_seconds: what only a run's first time
  // step pays (the BVH, and mapping the image memory for the first time).
  run["setup_seconds"] = r.max_of(&RankFigures::setup_seconds);
  run["bvh_build_seconds"] = r.max_of(&RankFigures::bvh_build_seconds);
  run["first_touch_seconds"] = r.max_of(&RankFigures::first_touch_seconds);
  run["codec_load_seconds"] = r.max_of(&RankFigures::codec_load_seconds);
  run["first_touch_bytes"] = std::uint64_t(r.max_of(&RankFigures::first_touch_bytes));
  // Page faults inside the run: near zero when setup mapped what the run
  // uses, so the task times above are steady state from the first image.
  run["run_minor_page_faults"] = std::uint64_t(r.max_of(&RankFigures::page_faults));
  run["render_seconds"] = r.max_of(&RankFigures::render_seconds);
  // Time compositing ran on a core (thread CPU time); waiting for one
  // (wall time minus that) apart: with PNG writes or renders beside it on
  // the same cores a composite's wall time is mostly waiting.
  run["composite_seconds"] = r.max_of(&RankFigures::composite_seconds);
  run["composite_wait_seconds"] = r.max_of(&RankFigures::composite_wait_seconds);
  run["gather_seconds"] = r.max_of(&RankFigures::gather_seconds);
  run["write_seconds"] = r.max_of(&RankFigures::write_seconds);
  // Reserved: what admission set aside (with an unlimited budget, admission
  // runs ahead of execution). Live: what the images really held at most.
  run["peak_reserved_bytes"] = std::uint64_t(r.max_of(&RankFigures::peak_reserved_bytes));
  run["peak_live_bytes"] = std::uint64_t(r.max_of(&RankFigures::peak_live_bytes));
}

// Sum over images of the slowest rank per image: the render term of the
// paper's equation 1, against max over ranks of the sum (equations 2-4).
double render_sum_of_max(const RunRecord& r) {
  double sum_of_max = 0;
  for (int i = 0; i < r.job.images; ++i) {
    double m = 0;
    for (int p = 0; p < r.ranks; ++p)
      m = std::max(m, r.views.render_seconds[std::size_t(p) * r.job.images + i]);
    sum_of_max += m;
  }
  return sum_of_max;
}

// The workload's imbalance at this rank count, a property of how the scene
// is split: the paper's imbalanced workload has geometry on 224 of its 512
// ranks.
nlohmann::ordered_json geometry_balance(const RunRecord& r) {
  double most = 0, total = 0;
  int with = 0;
  for (const RankFigures& f : r.figures) {
    most = std::max(most, f.triangles);
    total += f.triangles;
    with += f.triangles > 0;
  }
  return {{"max_over_mean_triangles", total > 0 ? most / (total / r.ranks) : 0.0},
          {"ranks_with_geometry", with},
          {"share_of_ranks_with_geometry", double(with) / r.ranks}};
}

nlohmann::ordered_json per_rank(const RunRecord& r) {
  auto all = nlohmann::ordered_json::array();
  for (int p = 0; p < r.ranks; ++p) {
    const RankFigures& f = r.figures[p];
    all.push_back({{"rank", p},
                   {"render_seconds", f.render_seconds},
                   {"composite_seconds", f.composite_seconds},
                   {"composite_wait_seconds", f.composite_wait_seconds},
                   {"gather_seconds", f.gather_seconds},
                   {"write_seconds", f.write_seconds},
                   {"run_seconds", f.run_seconds},
                   {"triangles", std::uint64_t(f.triangles)},
                   {"peak_reserved_bytes", std::uint64_t(f.peak_reserved_bytes)},
                   {"peak_live_bytes", std::uint64_t(f.peak_live_bytes)},
                   {"bytes_sent", std::uint64_t(f.bytes_sent)},
                   {"bytes_received", std::uint64_t(f.bytes_received)},
                   {"minor_page_faults", std::uint64_t(f.page_faults)},
                   {"render_costs", r.of_rank(r.views.render_seconds, p)},
                   {"active_pixels", r.of_rank(r.views.active_pixels, p)},
                   {"written_pixels", r.of_rank(r.views.written_pixels, p)},
                   {"written_first", r.of_rank(r.views.written_first, p)},
                   {"drawn_pixels", r.of_rank(r.views.drawn_pixels, p)}});
  }
  return all;
}

// run.json: the job, the machine, the times, the balance, every rank's figures.
nlohmann::ordered_json run_summary(const RunRecord& r) {
  nlohmann::ordered_json run;
  run["policy"] = r.options.policy;
  run["ranks"] = r.ranks;
  describe_job(run, r);
  describe_machine(run, r);
  describe_times(run, r);
  run["render_sum_of_max_seconds"] = render_sum_of_max(r);
  run["geometry"] = geometry_balance(r);
  run["per_rank"] = per_rank(r);
  for (auto& [key, value] : r.options.extra.items()) run[key] = value;
  return run;
}

}  // namespace

nlohmann::ordered_json run_job(const Job& job, const Plan& plan, const Comm& comm,
                               const RunOptions& options) {
  const int rank = comm.rank();
  const double t0 = MPI_Wtime();
  const Logger log = or_silent(options.log);
  const std::filesystem::path out = database_path(job.out);
  // Agreed: the same refusal on every rank is an Error as the Session's are.
  all_or_none(comm, "checking the run", [&] { check_run(job, out, comm, options); });
  // The CLI is a host of the Session like any other: the job's workload is
  // a producer of the step input, the database a sink.
  TraceRecorder trace;
  ProgressLogger progress(tasks_on(plan, rank) * std::size_t(1 + options.warm_steps),
                          options.policy.empty() ? "run" : options.policy, log);
  SubimageIndex subimages(options.subimage_dir, rank);
  Session session(comm.handle(), {.threads = options.threads,
                                  .budget_bytes = job.budget_bytes,
                                  .compositor = job.compositor,
                                  .log = log,
                                  .observers = run_observers(trace, progress, rank, options),
                                  .on_subimage = subimages.callback()});
  // What replay needs to tell a task's work from its time on a shared core.
  const int ranks_on_node = comm.ranks_on_node();
  const double cores_per_rank = cinesched::cores_per_rank(ranks_on_node);

  // Setup, outside the run's time: the workload, the sinks, the BVH, the
  // codecs and the first touch of the image memory.
  const double bvh_start = MPI_Wtime();
  std::optional<WorkloadStep> input;
  build_workload(input, job, comm, options);
  const ScalarColouring colouring = input->step().colouring;
  std::shared_ptr<CinemaSink> database;
  if (!job.out.empty()) {
    database = open_database(comm, job, options, out, *input);
    session.add_sink(database);
  }
  if (options.on_image) {
    session.add_sink(callback_sink(
        [&](const ImageEvent& e) { options.on_image(job.view_number(e.view), e.image); }));
  }
  session.prepare(input->step(), plan);
  const double bvh_build = MPI_Wtime() - bvh_start;
  // PNG needs no codecs; a rank that writes OpenEXR files loads them now.
  const double codec_load = load_codecs(
      comm, plan, database && options.write_images && job.type != ImageType::static_color);
  // The least this rank's images and scratch take at once in the plan's own
  // order: what every run of this plan holds, and what admission may exceed
  // only when a budget or unlimited memory lets renders run ahead.
  const FirstTouch touched =
      options.touch_memory ? options.touch_memory(plan.sequential_peak(rank)) : FirstTouch{};
  const double setup = MPI_Wtime() - t0;

  // Threads that run tasks: the workers, or the calling thread alone on a
  // rank that oneTBB allows no worker (bound to one core).
  const int task_threads = std::max(1, session.threads());
  log_run_start(log, comm, plan, job, session, task_threads, ranks_on_node);
  const StepInput step = steady_step(input);
  for (int k = 0; k < options.warm_steps; ++k) {
    session.render(step, plan);
    trace.clear();
    subimages.restart();  // the last step dumps the same files again
  }
  const long faults_before = minor_page_faults();
  const StepReport report = session.render(step, plan);
  const long faults = minor_page_faults() - faults_before;
  const RankStepFigures& local = report.local;
  subimages.write_index(comm);

  const RankFigures mine{setup,
                         bvh_build,
                         touched.seconds,
                         double(touched.bytes),
                         codec_load,
                         local.run_seconds,
                         local.render_seconds,
                         local.composite_seconds,
                         local.gather_seconds,
                         local.write_seconds,
                         local.composite_wait_seconds,
                         double(local.triangles),
                         double(local.peak_reserved_bytes),
                         double(local.peak_live_bytes),
                         double(local.bytes_sent),
                         double(local.bytes_received),
                         double(task_threads),
                         double(faults)};
  const CompositeCalls calls{.composites_in_place = std::uint64_t(report.composites_in_place),
                             .composites_as_messages = std::uint64_t(report.composites_as_messages),
                             .gathers_in_place = std::uint64_t(report.gathers_in_place),
                             .gathers_as_messages = std::uint64_t(report.gathers_as_messages)};
  // Every rank's figures on rank 0, its per-view ones on every rank.
  const RunRecord record{.job = job,
                         .options = options,
                         .ranks = comm.size(),
                         .colouring = colouring,
                         .tasks_on_calling_thread = session.threads() == 0,
                         .ranks_on_node = ranks_on_node,
                         .cores_per_rank = cores_per_rank,
                         .figures = gather_to_root(comm, &mine, 1),
                         .views = allgather_view_figures(
                             comm,
                             {render_costs_of(trace, job.images), local.active_pixels,
                              local.written_pixels, local.written_first, local.drawn_pixels},
                             job.images),
                         .calls = calls};
  nlohmann::ordered_json run;
  all_or_none(comm, "summarising the run", [&] {
    if (rank == 0) run = run_summary(record);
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
