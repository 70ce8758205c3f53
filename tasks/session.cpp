#include "tasks/session.hpp"

#include <array>
#include <chrono>
#include <optional>
#include <stdexcept>

#include "runtime/executor.hpp"
#include "runtime/kind_times.hpp"
#include "tasks/image_tasks.hpp"
#include "tasks/task_kinds.hpp"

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

// Throws unless every rank passed the same shape (collective).
void agree_on_shape(const Comm& comm, const Shape& shape) {
  const std::array<int, 4> mine{shape.images, shape.width, shape.height, int(shape.type)};
  std::array<int, 4> lo{}, hi{};
  check_mpi(MPI_Allreduce(mine.data(), lo.data(), 4, MPI_INT, MPI_MIN, comm.handle()),
            "MPI_Allreduce");
  check_mpi(MPI_Allreduce(mine.data(), hi.data(), 4, MPI_INT, MPI_MAX, comm.handle()),
            "MPI_Allreduce");
  if (lo != hi) {
    throw Error(comm.rank(), "checking the step",
                "the ranks passed different views, image sizes or types (views " +
                    std::to_string(lo[0]) + " to " + std::to_string(hi[0]) +
                    "): every rank must pass the same");
  }
}

}  // namespace

struct Session::Impl {
  Comm comm;
  SessionOptions options;
  Logger log;
  KindTimes times;  // before the executor, which observes through it
  Executor executor;
  std::vector<std::shared_ptr<ImageSink>> sinks;
  std::unique_ptr<Renderer> renderer;
  std::size_t triangles = 0;
  std::optional<Shape> planned_shape;
  std::optional<PolicyPlan> planned;
  std::int64_t steps = 0;

  Impl(MPI_Comm host, SessionOptions opts)
      : comm(Comm(host).duplicate()),
        options(std::move(opts)),
        log(or_silent(options.log)),
        executor(comm, {.threads = options.threads,
                        .memory_budget = options.budget_bytes,
                        .observers = {&times},
                        .log = log}) {
    if (options.policy.make_plan == nullptr) {
      throw Error(comm.rank(), "starting the session",
                  "SessionOptions::policy is empty: pass find_policy(name)");
    }
  }

  Job job_for(const StepInput& step) const {
    Job job;
    job.images = int(step.views.size());
    job.width = step.width;
    job.height = step.height;
    job.type = step.type;
    job.compositor = options.compositor;
    job.budget_bytes = options.budget_bytes;
    return job;
  }
};

Session::Session(MPI_Comm comm, SessionOptions options)
    : impl_(std::make_unique<Impl>(comm, std::move(options))) {}

Session::~Session() = default;

int Session::threads() const { return impl_->executor.threads(); }

void Session::add_sink(std::shared_ptr<ImageSink> sink) {
  if (!sink) throw std::invalid_argument("Session::add_sink: null sink");
  impl_->sinks.push_back(std::move(sink));
}

StepReport Session::render(const StepInput& step) {
  Impl& s = *impl_;
  const Comm& comm = s.comm;
  const double start = now_seconds();
  StepReport report;
  report.index = s.steps++;  // every call counts, failed or not

  all_or_none(comm, "checking the step", [&] {
    if (std::string why = local_problem(step); !why.empty()) throw std::invalid_argument(why);
  });
  const Shape shape{int(step.views.size()), step.width, step.height, step.type};
  agree_on_shape(comm, shape);

  // The BVH: rebuilt when this rank's geometry changed (ranks may differ).
  double bvh = 0;
  all_or_none(comm, "building the BVH", [&] {
    if (!step.geometry_changed && s.renderer) return;
    const double t = now_seconds();
    s.renderer.reset();  // the old BVH goes before the new one is built
    s.executor.arena().execute([&] { s.renderer = std::make_unique<Renderer>(step.mesh); });
    s.triangles = step.mesh.indices.size() / 3;
    bvh = now_seconds() - t;
  });

  const Job job = s.job_for(step);
  report.plan_reused = s.planned_shape == shape;
  if (!report.plan_reused) {
    s.planned_shape.reset();
    all_or_none(comm, "planning the step", [&] {
      s.planned = s.options.policy.make_plan(job, comm.size());
      s.planned->plan.validate();
    });
    s.planned_shape = shape;
  }

  StepInfo info{step.time, step.cycle, report.index, &step.views, step.type};
  all_or_none(comm, "starting the sinks", [&] {
    for (auto& sink : s.sinks) sink->begin_step(info, comm, s.log);
  });

  ScalarColouring colouring = step.colouring;
  if (step.mesh.scalars.empty()) colouring.enabled = false;

  ImageOutput output;
  output.write_images = false;
  output.on_image = [&](int view, const Image& image) {
    for (auto& sink : s.sinks) sink->consume(info, view, image);
  };
  ImageTaskCounters counters;
  TaskBodies bodies = image_task_bodies(job, *s.renderer, step.views, colouring, output, counters);
  s.times.reset();
  RunReport run;
  try {
    run = s.executor.run(s.planned->plan, bodies);
  } catch (const Error&) {
    // Every rank is here together: the sinks drop what the step left.
    all_or_none(comm, "abandoning the step", [&] {
      for (auto& sink : s.sinks) sink->end_step(info, false, comm, s.log);
    });
    throw;
  }
  all_or_none(comm, "finishing the sinks", [&] {
    for (auto& sink : s.sinks) sink->end_step(info, true, comm, s.log);
  });

  // One reduction for the report: every rank returns the slowest's figures.
  std::array<double, 7> mine{
      now_seconds() - start,
      run.seconds,
      s.times.seconds_of(kinds::render),
      s.times.seconds_of(kinds::composite) + s.times.seconds_of(kinds::multi_composite),
      s.times.seconds_of(kinds::write),
      bvh,
      double(run.peak_reserved_bytes)};
  std::array<double, 7> worst{};
  check_mpi(MPI_Allreduce(mine.data(), worst.data(), 7, MPI_DOUBLE, MPI_MAX, comm.handle()),
            "MPI_Allreduce");
  report.images = shape.images;
  report.batch_size = s.planned->batch_size;
  report.seconds = worst[0];
  report.run_seconds = worst[1];
  report.render_seconds = worst[2];
  report.composite_seconds = worst[3];
  report.write_seconds = worst[4];
  report.bvh_seconds = worst[5];
  report.peak_reserved_bytes = std::uint64_t(worst[6]);
  return report;
}

}  // namespace cinesched
