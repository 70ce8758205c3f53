#include "session/session.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <iomanip>
#include <optional>
#include <span>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "composite/composite_cost.hpp"
#include "composite/shared_arena.hpp"
#include "policies/plan_size.hpp"
#include "runtime/executor.hpp"
#include "runtime/kind_times.hpp"
#include "runtime/node_memory.hpp"
#include "session/view_figures.hpp"
#include "tasks/estimated_run.hpp"
#include "tasks/image_cost_model.hpp"
#include "tasks/image_pool.hpp"
#include "tasks/image_tasks.hpp"
#include "tasks/task_kinds.hpp"
#include "tasks/time_budget.hpp"

namespace cinesched {
namespace {

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The step's shape: what the plan depends on, besides the rank count.
struct Shape {
  int images = 0, width = 0, height = 0;
  ImageType type = ImageType::static_color;
  friend bool operator==(const Shape&, const Shape&) = default;
};

// Why `step` is not a valid step on this rank, or "".
std::string local_problem(const StepInput& step) {
  if (step.views.empty()) return "the step has no views";
  if (step.width <= 0 || step.height <= 0)
    return "the image size must be positive, not " + std::to_string(step.width) + "x" +
           std::to_string(step.height);
  for (float Vec3::*axis : {&Vec3::x, &Vec3::y, &Vec3::z}) {
    if (!(step.bounds.lo.*axis < step.bounds.hi.*axis))
      return "the bounds must have lo < hi on every axis";
  }
  if (step.colouring.enabled && !(step.colouring.lo < step.colouring.hi))
    return "the colouring range must have lo < hi";
  return {};
}

// Throws the same Error on every rank unless every rank passed rank 0's
// shape, naming the first rank that did not (collective).
void agree_on_shape(const Comm& comm, const Shape& shape) {
  std::array<int, 4> root{shape.images, shape.width, shape.height, int(shape.type)};
  const std::array<int, 4> mine = root;
  check_mpi(MPI_Bcast(root.data(), 4, MPI_INT, 0, comm.handle()), "MPI_Bcast");
  int differs = mine == root ? comm.size() : comm.rank(), first = comm.size();
  check_mpi(MPI_Allreduce(&differs, &first, 1, MPI_INT, MPI_MIN, comm.handle()), "MPI_Allreduce");
  if (first == comm.size()) return;
  throw Error(AgreedOnEveryRank{}, first, "checking the step",
              "its views, image size or type differ from rank 0's (" + std::to_string(root[0]) +
                  " views at " + std::to_string(root[1]) + "x" + std::to_string(root[2]) +
                  "): every rank must pass the same",
              ErrorKind::bad_input);
}

// "writing the images of views 1-9 of step 4 (cycle 40, time 0.5)".
std::string describe_task(const Task& task, const StepInfo& info) {
  // C(i)'s args are {i, root}; every other kind's are its views.
  std::span<const std::int64_t> views = task.args;
  if (task.kind == kinds::composite) views = views.first(std::min<std::size_t>(views.size(), 1));
  std::string which;
  if (!views.empty()) {
    const auto [lo, hi] = std::minmax_element(views.begin(), views.end());
    which = views.size() == 1 ? "view " + std::to_string(*lo)
                              : "views " + std::to_string(*lo) + "-" + std::to_string(*hi);
  }
  std::string doing;
  if (task.kind == kinds::render) {
    doing = "rendering " + which;
  } else if (task.kind == kinds::composite || task.kind == kinds::multi_composite) {
    doing = "compositing " + which;
  } else if (task.kind == kinds::gather) {
    doing = "gathering " + which;
  } else if (task.kind == kinds::write) {
    doing = "delivering the images of " + which + " to the sinks";
  } else {
    doing = task.kind + " " + which;
  }
  std::ostringstream when;
  when << doing << " of step " << info.index << " (cycle " << info.cycle << ", time "
       << std::setprecision(17) << info.time << ")";
  return when.str();
}

// Runs a public entry point: what leaves it is an Error, except an MPI
// call that failed where no agreement can reach (runtime/comm.hpp), which
// ends the job as a collective failing in flight does (runtime/executor.hpp),
// rather than leave the other ranks waiting.
template <class Fn>
decltype(auto) at_boundary(const Comm& comm, Fn&& fn) {
  try {
    return fn();
  } catch (const MpiError& e) {
    std::fprintf(stderr, "cinesched: rank %d: %s; aborting\n", comm.rank(), e.what());
    std::fflush(stderr);
    comm.abort(3);
  }
}

// The largest of the plan's ranks' sequential peaks: the same on every rank.
std::uint64_t largest_sequential_peak(const Plan& plan) {
  const std::vector<std::uint64_t> peaks = plan.sequential_peaks();
  return peaks.empty() ? 0 : *std::max_element(peaks.begin(), peaks.end());
}

// How the step's composite calls ran (the same on every rank: each call's
// path is agreed).
CompositeCalls calls_of(const ImageTaskCounters& counters) {
  return {.composites_in_place = counters.composites_in_place,
          .composites_as_messages = counters.composites_as_messages,
          .gathers_in_place = counters.gathers_in_place,
          .gathers_as_messages = counters.gathers_as_messages};
}

}  // namespace

struct Session::Impl {
  Comm comm;
  SessionOptions options;
  Logger log;
  KindTimes times;  // before the executor, which observes through it
  // The Session's heap policy: its images recycled between steps, so a
  // step's pages are mapped once (image_pool.hpp); declared before the
  // executor and the compositor, whose images return here.
  ImagePool images;
  std::uint64_t last_peak_live = 0;
  Executor executor;
  // Under a memory budget the compositor keeps no buffers between
  // composites: they would be memory outside every reservation.
  CompositeContext compositing;
  std::vector<std::shared_ptr<ImageSink>> sinks;
  bool null_sink = false;  // add_sink(nullptr): the next step's check refuses it
  std::unique_ptr<Renderer> renderer;
  std::size_t triangles = 0;
  bool has_scalars = false;            // the BVH's mesh came with scalars
  std::optional<Shape> planned_shape;  // the shape `planned` was made for
  std::optional<PolicyPlan> planned;
  std::int64_t steps = 0;
  // Time-budget mode and learning policies: what the last step measured.
  std::optional<StepCosts> last_costs;
  std::shared_ptr<const MeasuredRun> last_run;  // last_costs->run, shared with learning plans
  bool costs_changed = false;                   // since the plan was made
  int ranks_on_node = 1;
  // Agreed once (agree_on_arena): the step's images go in a node-shared
  // arena, as no rank has a memory budget and none asks for messages.
  bool arena_wanted = false;
  bool arena_possible = true;  // until an arena could not be made (several nodes, no room)
  // The last step's peak_live_bytes, max over ranks (the report's reduction):
  // with the plan's own peaks, what sizes the arena, the same on every rank.
  std::uint64_t peak_live_all = 0;
  std::uint64_t planned_peak = 0;  // `planned`'s sequential peak, max over ranks
  double cores_per_rank = 0;
  std::uint64_t memory_per_rank = 0;  // this node's over its ranks of the Session

  // What prepare() found, for the render() that follows.
  struct Prepared {
    const Plan* plan = nullptr;
    int batch_size = 0;
    std::string policy, plan_costs;  // the plan's policy (adaptive: its choice), and costs
    bool plan_reused = false;
    double bvh_seconds = 0;
  };

  Impl(MPI_Comm host, SessionOptions opts)
      : comm(Comm(host).duplicate()),
        options(std::move(opts)),
        log(or_silent(options.log)),
        executor(comm, {.threads = options.threads,
                        .memory_budget = options.budget_bytes,
                        .observers = observers_with(options.observers, &times),
                        .log = log}),
        compositing(executor.comm(), options.budget_bytes == kUnlimitedBytes
                                         ? CompositeContext::kDefaultCacheBytes
                                         : 0),
        ranks_on_node(comm.ranks_on_node()),
        cores_per_rank(cinesched::cores_per_rank(ranks_on_node)),
        memory_per_rank(node_memory_bytes() / std::uint64_t(ranks_on_node)) {
    compositing.new_image = [this](ImageType t, int w, int h) { return images.take(t, w, h); };
    compositing.new_shared_image = [this](ImageType t, int w, int h) {
      return images.take_shared(t, w, h);
    };
    const int cores = node_cores();
    if (comm.rank() == 0 && ranks_on_node > cores)
      log->warn("{} ranks of the Session share a node of {} cores: they will wait for each other",
                ranks_on_node, cores);
  }

  // The pool's arena images go back before the arena goes.
  ~Impl() { images.use_arena(nullptr); }

  // The static half of the arena, once when the Session starts
  // (collective): `shared` under a memory budget is refused, and whether
  // any step takes an arena is agreed, as ranks may differ in budget: none
  // if any rank has one or asks for messages. The pages an arena keeps
  // mapped would be memory outside every reservation, as kept pool images
  // would.
  void agree_on_arena() {
    const CompositeTransport transport = options.compositor.transport;
    const bool budgeted = options.budget_bytes != kUnlimitedBytes;
    all_or_none(comm, "starting the Session", [&] {
      if (transport == CompositeTransport::shared && budgeted) {
        throw std::invalid_argument(
            "compositor transport 'shared' needs an unlimited memory budget: the node-shared "
            "arena's pages would lie outside the budget's reservations (use 'auto' or "
            "'messages')");
      }
    });
    int refused = transport == CompositeTransport::messages || budgeted;
    check_mpi(MPI_Allreduce(MPI_IN_PLACE, &refused, 1, MPI_INT, MPI_MAX, comm.handle()),
              "MPI_Allreduce");
    arena_wanted = refused == 0;
  }

  // On one node the step's images lie in a node-shared arena, so that its
  // composites run in place (composite/shared_composite.hpp): sized, like
  // the pool, for what a step holds at once (the last step's peak, at least
  // the plan's own order's, both max over ranks), with a quarter more, and
  // made again when a step needs more. `plan_peak` and peak_live_all are the
  // same on every rank, so every rank decides alike without a message;
  // making the arena is collective.
  void ensure_shared_arena(std::uint64_t plan_peak) {
    if (!arena_wanted || !arena_possible) return;  // agreed
    const std::uint64_t need = std::max(peak_live_all, plan_peak);
    const std::uint64_t want = need + need / 4;
    const SharedArena* arena = compositing.shared_arena();
    if (arena != nullptr && arena->bytes() >= want) return;
    images.use_arena(nullptr);
    std::string why;
    arena_possible = compositing.share_node_memory(std::size_t(want), &why);
    images.use_arena(compositing.shared_arena());
    all_or_none(comm, "making the node-shared image arena", [&] {
      if (!arena_possible && options.compositor.transport == CompositeTransport::shared) {
        throw std::invalid_argument("compositor transport 'shared' is not possible: " + why);
      }
    });
    if (!arena_possible && comm.rank() == 0) {
      log->info("composites go as messages: no node-shared arena ({})", why);
    }
  }

  // The transport the Session's model gives its composites: the one most
  // of the last measured step's took (as replay reads a run), or before any
  // step measured, in place where an arena is wanted and the ranks share a
  // node. The same on every rank.
  CompositeTransport modelled_transport() const {
    if (last_run) return last_run->job.compositor.transport;
    return arena_wanted && arena_possible && ranks_on_node == comm.size()
               ? CompositeTransport::shared
               : CompositeTransport::messages;
  }

  // request_for(step) as the model costs it: on modelled_transport().
  PlanRequest modelled_request(const StepInput& step) const {
    PlanRequest request = request_for(step);
    request.compositor.transport = modelled_transport();
    return request;
  }

  bool measures(const StepInput& step) const {
    return step.time_budget_seconds > 0 || options.policy.learns;
  }

  SimulatedMachine machine() const {
    return {.threads = std::max(1, executor.threads()),
            .memory_budget = options.budget_bytes,
            .cores_per_rank = cores_per_rank,
            .collective_threads = kCollectiveCoreShare};
  }

  static std::vector<Observer*> observers_with(std::vector<Observer*> v, Observer* o) {
    v.push_back(o);
    return v;
  }

  // What the policy plans `step` from; a learning one, from the last step's costs.
  PlanRequest request_for(const StepInput& step) const {
    return {.ranks = comm.size(),
            .images = int(step.views.size()),
            .width = step.width,
            .height = step.height,
            .type = step.type,
            .compositor = options.compositor,
            .budget_bytes = options.budget_bytes,
            .measured = options.policy.learns ? last_run : nullptr};
  }

  // Checks the step on every rank, then builds what changed: the BVH of
  // this rank's geometry, and the plan when no plan is `given` and the shape
  // differs from the last one.
  Prepared prepare(const StepInput& step, const Plan* given) {
    all_or_none(comm, "checking the step", [&] {
      if (null_sink) {
        null_sink = false;  // refused once: the Session goes on without it
        throw std::invalid_argument("Session::add_sink: null sink");
      }
      if (std::string why = local_problem(step); !why.empty()) throw std::invalid_argument(why);
    });
    const Shape shape{int(step.views.size()), step.width, step.height, step.type};
    agree_on_shape(comm, shape);
    if (given) check_memory(step, *given);  // before the BVH too

    Prepared p;
    all_or_none(comm, "building the BVH", [&] {
      if (!step.geometry_changed && renderer) return;
      const double t = now_seconds();
      renderer.reset();  // the old BVH goes before the new one is built
      executor.arena().execute([&] { renderer = std::make_unique<Renderer>(step.mesh); });
      triangles = step.mesh.indices.size() / 3;
      has_scalars = !step.mesh.scalars.empty();
      p.bvh_seconds = now_seconds() - t;
    });

    if (given) {
      p.plan = given;
      p.batch_size = 0;
      return p;
    }
    p.plan_reused = planned_shape == shape && !(options.policy.learns && costs_changed);
    if (!p.plan_reused) {
      planned_shape.reset();
      all_or_none(comm, "planning the step", [&] {
        if (options.policy.make_plan == nullptr)
          throw std::invalid_argument("SessionOptions::policy is empty: pass find_policy(name)");
        planned = make_plan_within(options.policy, modelled_request(step), memory_per_rank);
        planned_peak = largest_sequential_peak(planned->plan);
      });
      // Once per plan, not per step: a reused plan holds what it held.
      check_memory(step, planned->plan);
      planned_shape = shape;
      costs_changed = false;
    }
    p.plan = &planned->plan;
    p.batch_size = planned->batch_size;
    const nlohmann::ordered_json& details = planned->details;
    p.policy = details.contains("chosen_policy") ? details["chosen_policy"].get<std::string>()
                                                 : std::string(options.policy.name);
    if (details.contains("costs")) p.plan_costs = details["costs"].get<std::string>();
    return p;
  }

  // Every rank's images of the plan must fit its memory before anything is
  // allocated for them (a step too large is the caller's input).
  void check_memory(const StepInput& step, const Plan& plan) {
    all_or_none(comm, "checking the step's memory", [&] {
      if (std::string why =
              plan_memory_problem(request_for(step), plan, comm.rank(), memory_per_rank);
          !why.empty())
        throw std::invalid_argument(why);
    });
  }

  // The views this step renders: all, or in time-budget mode the prefix
  // the model predicts to fit (the same on every rank: the costs are).
  std::vector<View> chosen_views(const StepInput& step, const Plan* given, StepReport& report) {
    report.views_requested = int(step.views.size());
    if (given || step.time_budget_seconds <= 0 || step.views.empty()) return step.views;
    std::vector<View> views = step.views;
    all_or_none(comm, "choosing the views that fit the time budget", [&] {
      if (options.policy.make_plan == nullptr)
        throw std::invalid_argument("SessionOptions::policy is empty: pass find_policy(name)");
      const PlanRequest request = modelled_request(step);
      const StepCosts costs = last_costs ? *last_costs : StepCosts{estimated_run(request), 1.0};
      const ViewChoice choice =
          choose_views(options.policy, request, costs, machine(), step.time_budget_seconds);
      views.resize(std::size_t(choice.views));
      report.predicted_seconds = choice.predicted_seconds;
    });
    return views;
  }

  // Every rank's per-view render costs and active pixels of the step, and
  // how far the model was from the step's real time.
  void measure(const StepInput& step, const Plan& plan, const std::string& policy,
               const ImageTaskCounters& counters, double step_seconds) {
    const int n = int(step.views.size()), P = comm.size();
    const ViewFigures all = allgather_view_figures(
        comm,
        {counters.render_seconds, counters.active_pixels, counters.written_pixels,
         counters.written_first, counters.drawn_pixels},
        n);
    double write = times.seconds_of(kinds::write), writes = 0, slowest = 0;
    check_mpi(MPI_Allreduce(&write, &writes, 1, MPI_DOUBLE, MPI_SUM, comm.handle()),
              "MPI_Allreduce");
    // The slowest rank's step: every rank must scale alike to choose alike.
    check_mpi(MPI_Allreduce(&step_seconds, &slowest, 1, MPI_DOUBLE, MPI_MAX, comm.handle()),
              "MPI_Allreduce");
    StepCosts costs;
    MeasuredRun& run = costs.run;
    run.source = "session";
    run.job = job_of_request(request_for(step));
    // The transport the step's composites took, modelled as replay models
    // a recorded run (CompositeCalls::modelled): in place at the scan rate
    // fitted below where most of them ran in place.
    run.composite_calls = calls_of(counters);
    run.recorded_composite_transport_used = run.composite_calls->used();
    run.requested_composite_transport = std::string(to_string(options.compositor.transport));
    run.job.compositor.transport = run.composite_calls->modelled();
    run.composite_transport = std::string(to_string(run.job.compositor.transport));
    run.composite_transport_basis = "recorded";
    run.policy = std::string(options.policy.name);
    run.threads = std::max(1, executor.threads());
    run.cores_per_rank = cores_per_rank;
    run.images_written = true;
    run.rank_counts = {P};
    run.ranks = P;
    run.render = all.render_seconds;
    run.active_pixels.assign(all.active_pixels.begin(), all.active_pixels.end());
    run.written_pixels.assign(all.written_pixels.begin(), all.written_pixels.end());
    run.written_first.assign(all.written_first.begin(), all.written_first.end());
    run.drawn_pixels.assign(all.drawn_pixels.begin(), all.drawn_pixels.end());
    run.write_seconds_per_image = writes / n;
    // This machine's compositing and scan rates, from the step's own
    // collectives: the least busy rank's composite time, which waited least
    // for the others (what replay fits to a run.json).
    double composite = times.seconds_of(kinds::composite) +
                       times.seconds_of(kinds::multi_composite) + times.seconds_of(kinds::gather);
    double least = 0;
    check_mpi(MPI_Allreduce(&composite, &least, 1, MPI_DOUBLE, MPI_MIN, comm.handle()),
              "MPI_Allreduce");
    run.composite_busy_seconds = least;
    run.policy = policy;
    int samples = 0;
    const NetworkModel preset = network_preset("shared-memory");
    costs.network = calibrate(run, plan, preset, &samples);
    const bool fitted =
        samples > 0 &&
        (costs.network.composite_bytes_per_second != preset.composite_bytes_per_second ||
         costs.network.scan_pixels_per_second != preset.scan_pixels_per_second ||
         costs.network.latency_seconds != preset.latency_seconds);
    const bool in_place = run.job.compositor.transport == CompositeTransport::shared;
    const std::string fit =
        fitted ? fmt::format(
                     "shared-memory preset with compositing {:.3g} GB/s and scanning "
                     "{:.3g} Gpixel/s fitted to this Session's last measured step",
                     costs.network.composite_bytes_per_second * 1e-9,
                     costs.network.scan_pixels_per_second * 1e-9)
               : std::string(StepCosts::kPresetNetworkNote);
    costs.network_note = fmt::format(
        "composites modelled {}: {} of the last measured step's {} composite calls ran so ({} "
        "in place, {} as messages; gathers {} in place, {} as messages); {}",
        in_place ? "in place (every rank scans its share of the batch's drawn pixels; an "
                   "allgather and a barrier per composite)"
                 : "as messages",
        in_place ? run.composite_calls->composites_in_place
                 : run.composite_calls->composites_as_messages,
        run.composite_calls->composites_in_place + run.composite_calls->composites_as_messages,
        run.composite_calls->composites_in_place, run.composite_calls->composites_as_messages,
        run.composite_calls->gathers_in_place, run.composite_calls->gathers_as_messages, fit);
    const ImageCostModel model(run, costs.network);
    const double simulated = simulate(plan, model, machine()).seconds;
    costs.scale = simulated > 0 ? slowest / simulated : 1.0;
    last_run = std::make_shared<const MeasuredRun>(costs.run);
    last_costs = std::move(costs);
    costs_changed = true;
  }

  // The step failed on every rank: the first `begun` sinks drop what it
  // left, then every sink hears the outcome.
  void abandon_sinks(const StepInfo& info, std::size_t begun) {
    std::optional<Error> first;
    for (std::size_t k = 0; k < begun; ++k) {
      try {
        all_or_none(comm, "abandoning the step",
                    [&] { sinks[k]->end_step(info, false, comm, log); });
      } catch (const Error& e) {
        if (!first) first = e;
      }
    }
    tell_outcome(info, false);
    if (first)
      log->warn("rank {}: a sink failed to drop a failed step: {}", comm.rank(), first->what());
  }

  // Commits the step in every sink, each agreed on every rank; a sink that
  // fails makes the later ones abort instead, and the step an Error.
  void commit_sinks(const StepInfo& info) {
    std::optional<Error> failure;
    for (auto& sink : sinks) {
      const bool commit = !failure;
      try {
        all_or_none(comm, commit ? "finishing the sinks" : "abandoning the step",
                    [&] { sink->end_step(info, commit, comm, log); });
      } catch (const Error& e) {
        if (!failure) failure = e;
      }
    }
    tell_outcome(info, !failure);
    if (failure) throw *failure;
  }

  // step_outcome of every sink, on every rank; the first that throws is the
  // step's Error once every sink has heard it.
  void tell_outcome(const StepInfo& info, bool succeeded) {
    std::string failure;
    for (auto& sink : sinks) {
      try {
        sink->step_outcome(info, succeeded);
      } catch (const std::exception& e) {
        if (failure.empty()) failure = e.what();
      } catch (...) {
        if (failure.empty()) failure = "unknown exception";
      }
    }
    all_or_none(comm, "telling the sinks the step's outcome", [&] {
      if (!failure.empty()) throw std::runtime_error(failure);
    });
  }

  // The executor's Error in the host's words: which views of which step a
  // failed task was working on, not the plan's task name; a plan refused
  // before any task ran, as "running the plan". Agreed as the executor's was.
  static Error described(const Error& e, const Plan& plan, const StepInfo& info) {
    if (e.task().empty())
      return Error(AgreedOnEveryRank{}, e.rank(), "running the plan", e.message(), e.kind());
    const Task* task = nullptr;
    for (const Task& t : plan.tasks())
      if (t.name == e.task()) task = &t;
    if (!task) return e;
    return Error(AgreedOnEveryRank{}, e.rank(), describe_task(*task, info), e.message(), e.kind());
  }

  StepReport render(const StepInput& requested, const Plan* given) {
    executor.check_calling_thread();  // before any MPI call
    const double start = now_seconds();
    StepReport report;
    report.index = steps++;  // every call counts, failed or not
    std::vector<View> views = chosen_views(requested, given, report);
    const StepInput* chosen = &requested;
    StepInput fewer;
    if (views.size() != requested.views.size()) {
      fewer = requested;
      fewer.views = std::move(views);
      chosen = &fewer;
    }
    const StepInput& step = *chosen;
    const Prepared prepared = prepare(step, given);

    StepInfo info{step.time, step.cycle, report.index, &step.views, step.type};
    std::size_t begun = 0;  // sinks whose begin_step succeeded everywhere
    try {
      for (; begun < sinks.size(); ++begun)
        all_or_none(comm, "starting the sinks", [&] { sinks[begun]->begin_step(info, comm, log); });
    } catch (const Error&) {
      abandon_sinks(info, begun);
      throw;
    }

    ScalarColouring colouring = step.colouring;
    colouring.enabled = colouring.enabled && has_scalars;
    ImageOutput output;
    output.on_subimage = options.on_subimage;
    output.on_image = [&](int view, const Image& image) {
      for (auto& sink : sinks) sink->consume(info, view, image);
    };
    ImageTaskCounters counters;
    const PlanRequest request = request_for(step);
    ensure_shared_arena(given ? largest_sequential_peak(*given) : planned_peak);
    TaskBodies bodies = image_task_bodies(request, *renderer, step.views, colouring, compositing,
                                          output, counters, &images);
    // Keep what this step will hold at once (what the last one held, at
    // least the plan's own order's peak); under a memory budget nothing, as
    // kept images would be memory outside every reservation.
    images.set_limit(
        options.budget_bytes == kUnlimitedBytes
            ? std::max<std::uint64_t>(last_peak_live, prepared.plan->sequential_peak(comm.rank()))
            : 0);
    times.reset();
    RunReport run;
    try {
      run = executor.run(*prepared.plan, bodies);
    } catch (const Error& e) {
      // Agreed: every rank is here together (the executor agrees on failed
      // tasks and on refused plans): the sinks drop what the step left.
      abandon_sinks(info, sinks.size());
      throw described(e, *prepared.plan, info);
    }
    commit_sinks(info);

    RankStepFigures& local = report.local;
    local.run_seconds = run.seconds;
    local.render_seconds = times.seconds_of(kinds::render);
    local.composite_seconds =
        times.cpu_seconds_of(kinds::composite) + times.cpu_seconds_of(kinds::multi_composite);
    local.composite_wait_seconds = times.seconds_of(kinds::composite) +
                                   times.seconds_of(kinds::multi_composite) -
                                   local.composite_seconds;
    local.gather_seconds = times.seconds_of(kinds::gather);
    local.write_seconds = times.seconds_of(kinds::write);
    local.bvh_seconds = prepared.bvh_seconds;
    local.triangles = triangles;
    local.peak_reserved_bytes = run.peak_reserved_bytes;
    local.peak_live_bytes = run.peak_live_bytes;
    last_peak_live = run.peak_live_bytes;
    local.bytes_sent = counters.bytes_sent;
    local.bytes_received = counters.bytes_received;
    local.active_pixels = counters.active_pixels;
    local.written_pixels = counters.written_pixels;
    local.written_first = counters.written_first;
    local.drawn_pixels = counters.drawn_pixels;
    if (measures(step) && !given) {
      // Its collectives come before anything in it can throw (the model's
      // fit, on the same figures on every rank), so it is agreed as a whole.
      all_or_none(comm, "measuring the step", [&] {
        measure(step, *prepared.plan, prepared.policy, counters, now_seconds() - start);
      });
    }

    // One reduction for the report: every rank returns the slowest's
    // figures (and keeps the largest peak of live bytes, for the arena).
    std::array<double, 10> mine{
        now_seconds() - start,           local.run_seconds,     local.render_seconds,
        local.composite_seconds,         local.write_seconds,   local.bvh_seconds,
        double(run.peak_reserved_bytes), double(ranks_on_node), local.composite_wait_seconds,
        double(run.peak_live_bytes)};
    std::array<double, 10> worst{};
    check_mpi(MPI_Allreduce(mine.data(), worst.data(), int(worst.size()), MPI_DOUBLE, MPI_MAX,
                            comm.handle()),
              "MPI_Allreduce");
    report.images = int(step.views.size());
    report.threads = std::max(1, executor.threads());
    report.tasks_on_calling_thread = executor.threads() == 0;
    report.batch_size = prepared.batch_size;
    report.policy = prepared.policy;
    report.plan_costs = prepared.plan_costs;
    if (measures(step)) {
      report.cost_network =
          (last_costs ? last_costs->network_note
                      : fmt::format("composites modelled {} (no step measured yet); {}",
                                    modelled_transport() == CompositeTransport::shared
                                        ? "in place, as the Session has a node-shared arena"
                                        : "as messages",
                                    StepCosts::kPresetNetworkNote)) +
          fmt::format(
              "; a collective beside local tasks takes {} of a core (assumed, fitted on the "
              "development machine; the model's time scale is fitted to each measured step)",
              kCollectiveCoreShare);
    }
    report.plan_reused = prepared.plan_reused;
    report.seconds = worst[0];
    report.run_seconds = worst[1];
    report.render_seconds = worst[2];
    report.composite_seconds = worst[3];
    report.write_seconds = worst[4];
    report.bvh_seconds = worst[5];
    report.peak_reserved_bytes = std::uint64_t(worst[6]);
    report.ranks_on_node = int(worst[7]);
    report.composite_wait_seconds = worst[8];
    peak_live_all = std::uint64_t(worst[9]);
    const CompositeCalls calls = calls_of(counters);
    report.composite_transport_used = calls.used();
    report.composites_in_place = int(calls.composites_in_place);
    report.composites_as_messages = int(calls.composites_as_messages);
    report.gathers_in_place = int(calls.gathers_in_place);
    report.gathers_as_messages = int(calls.gathers_as_messages);
    return report;
  }
};

Session::Session(MPI_Comm comm, SessionOptions options) {
  // Agreed on the host's communicator, as the Session's own is what is being
  // made: a rank whose start failed (its options, oneTBB) fails every rank's.
  const Comm host(comm);
  at_boundary(host, [&] {
    all_or_none(host, "starting the Session",
                [&] { impl_ = std::make_unique<Impl>(comm, std::move(options)); });
    impl_->agree_on_arena();
  });
}

Session::~Session() = default;

int Session::threads() const { return impl_->executor.threads(); }

void Session::add_sink(std::shared_ptr<ImageSink> sink) {
  if (sink) {
    impl_->sinks.push_back(std::move(sink));
  } else {
    impl_->null_sink = true;
  }
}

StepReport Session::render(const StepInput& step) {
  return at_boundary(impl_->comm, [&] { return impl_->render(step, nullptr); });
}

StepReport Session::render(const StepInput& step, const Plan& plan) {
  return at_boundary(impl_->comm, [&] { return impl_->render(step, &plan); });
}

const Plan& Session::prepare(const StepInput& step) {
  impl_->executor.check_calling_thread();
  return *at_boundary(impl_->comm, [&] { return impl_->prepare(step, nullptr).plan; });
}

const Plan& Session::prepare(const StepInput& step, const Plan& plan) {
  impl_->executor.check_calling_thread();
  return *at_boundary(impl_->comm, [&] { return impl_->prepare(step, &plan).plan; });
}

}  // namespace cinesched
