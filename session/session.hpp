#pragma once
/// @brief Session: cinesched embedded in a host's time loop.
///
/// One Session lives across the host's time steps on the host's
/// communicator. It owns what a step reuses: a private duplicate of the
/// communicator, a oneTBB arena of its own (the host's thread limits are
/// untouched), the plan while the step's shape (views, image size and
/// type) holds, and each rank's BVH while its geometry holds.
///
///   cinesched::Session session(comm, {.policy = cinesched::find_policy("no-gather")});
///   session.add_sink(std::make_shared<cinesched::CinemaSink>("out/run.cdb"));
///   for (each time step) {
///     cinesched::StepInput step{.time = t, .mesh = {positions, indices, scalars}, ...};
///     try { session.render(step); } catch (const cinesched::Error& e) { ... }
///   }
///
/// Errors: the constructor, prepare() and render() let only cinesched::Error
/// out (runtime/error.hpp: kind, rank, task, message), the same on every
/// rank, when anything failed on any rank (bad input on one rank, a plan or
/// budget that cannot fit, a sink or task that threw, an allocation); the
/// Session and its sinks stay usable for the next step. Only a failure
/// inside a collective in flight or of an MPI call on the Session's own
/// communicators ends the job (runtime/executor.hpp). A call from a thread
/// MPI's level does not allow is a precondition: std::logic_error on that
/// rank, before any MPI call.
///
/// Launch: any MPI thread level and any core binding. Every MPI call of a
/// step is made by the thread that calls render(); below
/// MPI_THREAD_SERIALIZED that must be the thread that initialised MPI. A
/// rank that oneTBB allows no worker (bound to one core) runs its tasks on
/// that thread too (StepReport::tasks_on_calling_thread).
#include <mpi.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <cinesched/composite/compositor.hpp>
#include <cinesched/policies/policy.hpp>
#include <cinesched/runtime/error.hpp>
#include <cinesched/runtime/logger.hpp>
#include <cinesched/runtime/memory_budget.hpp>
#include <cinesched/runtime/observer.hpp>
#include <cinesched/tasks/image_sink.hpp>
#include <cinesched/tasks/policy.hpp>
#include <cinesched/tasks/step_input.hpp>

namespace cinesched {

struct SessionOptions {
  /// Any of policies() (policies/policy.hpp), by find_policy(name); by
  /// default no-gather, as in Python.
  Policy policy = find_policy("no-gather");
  /// Workers per rank; 0 = the node's cores divided among its ranks, within
  /// what oneTBB allows the process (none: the calling thread runs the tasks).
  int threads = 0;
  std::uint64_t budget_bytes = kUnlimitedBytes;  // per rank, images and compositor buffers
  CompositeOptions compositor;
  Logger log;  // null: silent
  /// Observers of every step's tasks (a TraceRecorder, a ProgressLogger),
  /// which must outlive the Session.
  std::vector<Observer*> observers;
  /// Diagnostics: called with every sub-image before it is composited, on
  /// the rank that rendered it, from a worker thread (view index, image).
  std::function<void(int, const Image&)> on_subimage;
};

/// What one step did on this rank alone.
struct RankStepFigures {
  double run_seconds = 0;
  double render_seconds = 0, composite_seconds = 0, gather_seconds = 0, write_seconds = 0;
  double composite_wait_seconds = 0;
  double bvh_seconds = 0;
  std::size_t triangles = 0;
  std::uint64_t peak_reserved_bytes = 0, peak_live_bytes = 0;
  std::uint64_t bytes_sent = 0, bytes_received = 0;
  std::vector<std::uint64_t> active_pixels;   // of this rank's sub-image of each view
  std::vector<std::uint64_t> written_pixels;  // of its written span (Image::written_span)
  std::vector<std::uint64_t> written_first;   // that span's first pixel
  std::vector<std::uint64_t> drawn_pixels;    // of its drawn bands (Image::drawn), read by C
};

/// What one step did, the same on every rank (max over ranks).
struct StepReport {
  std::int64_t index = 0;
  int images = 0;  // rendered and delivered
  int views_requested = 0;
  double predicted_seconds = 0;  // time-budget mode: what the model expected of `images`
  int batch_size = 0;
  std::string policy;      // whose plan ran: the Session's, or the one adaptive chose
  std::string plan_costs;  // learning policies: "estimated" or "measured"; else ""
  /// Time budget or a learning policy: the transport the model gives the
  /// composites (in place where the last measured step's mostly ran in
  /// place, or before any, where the Session has a node-shared arena), the
  /// collectives' rates it uses next, the shared-memory preset (fitted on
  /// the development machine) until a step measured this one's, and the
  /// share of a core the model gives a collective beside local tasks (an
  /// assumption the Session does not measure); else "".
  std::string cost_network;
  int threads = 0;  // per rank that ran tasks: the workers, or 1 (the calling thread)
  bool tasks_on_calling_thread = false;  // no worker: every task ran on the caller's thread
  int ranks_on_node = 0;                 // of the Session's ranks, on this rank's node (max)
  double seconds = 0;                    // render(): the whole step
  double run_seconds = 0;                // of which the plan's tasks
  double render_seconds = 0;             // busy time summed over a rank's tasks
  /// Time the composites ran on a core (their thread's CPU time, MPI's
  /// polling for peers included), comparable with a compositor timed alone.
  double composite_seconds = 0;
  /// The rest of the composites' wall time: waiting for a core that other
  /// threads held (or blocked in the kernel).
  double composite_wait_seconds = 0;
  double write_seconds = 0;  // inside the sinks' consume()
  double bvh_seconds = 0;    // 0 when the geometry was unchanged
  /// How the step's composites moved pixels (the same on every rank):
  /// C(i) and MC calls, and gathers, in place through the node-shared arena
  /// or as messages (transport auto falls back to messages per call where
  /// it cannot run in place); composite_transport_used is "shared" (every
  /// call in place), "messages" (none), "mixed", or "none" (no call).
  std::string composite_transport_used;
  int composites_in_place = 0, composites_as_messages = 0;
  int gathers_in_place = 0, gathers_as_messages = 0;
  bool plan_reused = false;
  std::uint64_t peak_reserved_bytes = 0;
  RankStepFigures local;  // this rank's own figures
};

class Session {
 public:
  /// Collective over `comm`. Throws cinesched::Error on every rank if MPI
  /// or oneTBB cannot give what the options ask for.
  Session(MPI_Comm comm, SessionOptions options = {});
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// Adds a sink for every later step; call alike on every rank. A null
  /// sink is not added, and the next step's check refuses it (bad_input).
  void add_sink(std::shared_ptr<ImageSink> sink);

  /// Renders, composites and delivers one step (collective).
  StepReport render(const StepInput& step);
  /// The same with a plan of the caller's (made by a policy for this step's
  /// shape and this communicator's size) instead of the Session's policy.
  StepReport render(const StepInput& step, const Plan& plan);

  /// Checks the step, builds the BVH and the plan render() would use, and
  /// returns that plan, without running it (collective): a host's warm-up.
  const Plan& prepare(const StepInput& step);
  const Plan& prepare(const StepInput& step, const Plan& plan);

  /// Worker threads per rank; 0 when the calling thread runs the tasks.
  int threads() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cinesched
