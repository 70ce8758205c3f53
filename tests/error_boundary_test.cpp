// The error boundary (runtime/error.hpp): a host that catches cinesched::Error
// alone gets one for every class of failure, of the right kind and naming
// the right rank, with the same words on every rank, after which the
// Session works again. Anything else escaping on a rank fails the test (or,
// on one rank alone, leaves the others waiting: ctest's timeout).
#include <gtest/gtest.h>
#include <mpi.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <new>
#include <optional>
#include <string>

#include "policies/policy.hpp"
#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/workload.hpp"
#include "session/run_job.hpp"
#include "session/session.hpp"
#include "tasks/plan_request.hpp"
#include "tasks/policy_plan.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 32, kHeight = 24, kViews = 4;
const Box kBounds{{-1, -1, -1}, {1, 1, 1}};

// This rank's block of a small workload, which outlives the steps viewing it.
const TriangleMesh& my_mesh(const Comm& comm) {
  static const TriangleMesh mesh = build_workload(
      parse_workload("balanced"), Decomposition(comm.size(), 8, kBounds), comm.rank());
  return mesh;
}

StepInput step_at(const Comm& comm, double time) {
  StepInput step;
  step.time = time;
  step.cycle = std::int64_t(time * 10);
  step.mesh = my_mesh(comm).view();
  step.bounds = kBounds;
  step.views = make_views(CameraSetKind::cinema, kViews, kBounds, kWidth, kHeight);
  step.width = kWidth;
  step.height = kHeight;
  return step;
}

// What a host saw: the Error it caught, if any.
struct Caught {
  std::optional<Error> error;
  bool other = false;  // something else escaped
};

Caught call(const std::function<void()>& fn) {
  Caught c;
  try {
    fn();
  } catch (const Error& e) {
    c.error = e;
  } catch (...) {
    c.other = true;
  }
  return c;
}

// Rank 0's `text` on every rank (collective).
std::string rank0s(const Comm& comm, std::string text) {
  int length = int(text.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, comm.handle());
  text.resize(std::size_t(length));
  MPI_Bcast(text.data(), length, MPI_CHAR, 0, comm.handle());
  return text;
}

// `fn` threw one Error, and only that, on every rank, with the same words,
// of `kind`, naming `rank`, whose task starts with `task` and whose message
// holds `words`.
void expect_agreed(const Comm& comm, const std::function<void()>& fn, ErrorKind kind, int rank,
                   const std::string& task, const std::string& words) {
  const Caught c = call(fn);
  ASSERT_FALSE(c.other) << "something other than a cinesched::Error escaped on rank "
                        << comm.rank();
  int threw = c.error ? 1 : 0, everywhere = 0;
  MPI_Allreduce(&threw, &everywhere, 1, MPI_INT, MPI_MIN, comm.handle());
  ASSERT_TRUE(c.error) << "nothing thrown on rank " << comm.rank();
  ASSERT_EQ(everywhere, 1);
  const Error& e = *c.error;
  EXPECT_EQ(e.kind(), kind) << to_string(e.kind()) << ": " << e.what();
  EXPECT_EQ(e.rank(), rank) << e.what();
  EXPECT_TRUE(e.task().starts_with(task)) << e.what();
  EXPECT_NE(e.message().find(words), std::string::npos) << e.what();
  EXPECT_EQ(std::string(e.what()), rank0s(comm, e.what()))
      << "another Error on rank " << comm.rank();
}

// The last rank: a failure there alone is not rank 0's at 2 ranks.
int last(const Comm& comm) { return comm.size() - 1; }

// After an Error the Session renders the next step.
void expect_usable(Session& session, const Comm& comm, double time) {
  StepReport r;
  EXPECT_NO_THROW(r = session.render(step_at(comm, time)));
  EXPECT_EQ(r.images, kViews);
}

TEST(ErrorBoundary, APlanThatCannotRunOnOneRankIsBadInputNamingThatRank) {
  Comm comm(MPI_COMM_WORLD);
  Session session(MPI_COMM_WORLD, {.threads = 1});
  // The host's plan, of a task kind nothing runs: PlanError on the last rank.
  Plan plan(comm.size());
  plan.add_task({.kind = "no-such-kind", .name = "X", .rank = last(comm)});
  expect_agreed(
      comm, [&] { session.render(step_at(comm, 0.0), plan); }, ErrorKind::bad_input, last(comm),
      "running the plan", "no body is bound to it");
  expect_usable(session, comm, 0.1);
}

TEST(ErrorBoundary, ABudgetTooSmallIsBadInputWhetherThePolicyOrTheExecutorRefusesIt) {
  Comm comm(MPI_COMM_WORLD);
  const std::uint64_t image = image_bytes(ImageType::static_color, kWidth, kHeight);
  const std::uint64_t budget = comm.rank() == last(comm) ? image / 2 : kUnlimitedBytes;
  Session session(MPI_COMM_WORLD, {.threads = 1, .budget_bytes = budget});
  // The Session's policy plans within it (BudgetError while planning).
  expect_agreed(
      comm, [&] { session.render(step_at(comm, 0.0)); }, ErrorKind::bad_input, last(comm),
      "planning the step", std::to_string(image / 2));
  // A plan of the host's made for no budget: the executor refuses it.
  const PolicyPlan unlimited =
      find_policy("traditional")
          .make_plan({.ranks = comm.size(), .images = kViews, .width = kWidth, .height = kHeight});
  expect_agreed(
      comm, [&] { session.render(step_at(comm, 0.1), unlimited.plan); }, ErrorKind::bad_input,
      last(comm), "running the plan", std::to_string(image / 2));
}

TEST(ErrorBoundary, AMeshFileThatCannotBeReadIsBadInputOfEveryRank) {
  Comm comm(MPI_COMM_WORLD);
  const fs::path file = fs::temp_directory_path() /
                        ("cinesched_error_boundary_" + std::to_string(comm.size()) + ".ply");
  if (comm.rank() == 0) std::ofstream(file) << "ply\nformat nonsense\n";
  comm.barrier();
  Job job;
  job.workload = parse_workload("mesh:" + file.string());
  job.cells = 8;
  job.images = kViews;
  job.width = kWidth;
  job.height = kHeight;
  const PolicyPlan p = find_policy("no-gather").make_plan(job.plan_request(comm.size()));
  // Every rank reads the file and refuses it alike: rank 0 speaks for all.
  expect_agreed(
      comm, [&] { run_job(job, p.plan, comm, {.threads = 1}); }, ErrorKind::bad_input, 0,
      "building the workload", file.string());
  comm.barrier();
  if (comm.rank() == 0) fs::remove(file);
}

TEST(ErrorBoundary, ImagesBeyondARanksMemoryAreBadInputBeforeAnythingIsAllocated) {
  Comm comm(MPI_COMM_WORLD);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("render-then-composite"), .threads = 1});
  StepInput huge = step_at(comm, 0.0);
  huge.width = huge.height = 1 << 15;  // 8 GiB per static image, four held at once
  huge.views = make_views(CameraSetKind::cinema, kViews, kBounds);
  expect_agreed(
      comm, [&] { session.render(huge); }, ErrorKind::bad_input, 0, "checking the step's memory",
      "32768x32768 static images");
  expect_usable(session, comm, 0.1);
}

// A sink that throws `thrown` on the last rank while delivering step 0's
// images (no-gather: image i on rank i mod P, so that rank has one): an
// Error of `kind` naming that rank and the delivery; the next step works.
void expect_delivery_failure(const std::function<void()>& thrown, ErrorKind kind,
                             const std::string& words) {
  Comm comm(MPI_COMM_WORLD);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  std::atomic<bool> fail{true};
  session.add_sink(callback_sink([&](const ImageEvent&) {
    if (fail && comm.rank() == last(comm)) thrown();
  }));
  expect_agreed(
      comm, [&] { session.render(step_at(comm, 0.0)); }, kind, last(comm),
      "delivering the images of view", words);
  fail = false;
  expect_usable(session, comm, 0.1);
}

TEST(ErrorBoundary, AnAllocationThatFailsInATaskOnOneRankIsOutOfMemory) {
  expect_delivery_failure([] { throw OutOfMemory("out of memory copying an image"); },
                          ErrorKind::out_of_memory, "out of memory copying an image");
}

TEST(ErrorBoundary, ATaskThatFailsOnOneRankIsAFailureNamingThatRank) {
  expect_delivery_failure([] { throw std::runtime_error("the host's disk is full"); },
                          ErrorKind::failed, "the host's disk is full");
}

TEST(ErrorBoundary, OptionsRefusedOnOneRankAreBadInputOfTheConstructor) {
  Comm comm(MPI_COMM_WORLD);
  expect_agreed(
      comm, [&] { Session s(MPI_COMM_WORLD, {.threads = comm.rank() == last(comm) ? -1 : 1}); },
      ErrorKind::bad_input, last(comm), "", "thread count");
}

TEST(ErrorBoundary, ANullSinkOnOneRankIsBadInputOfTheNextStep) {
  Comm comm(MPI_COMM_WORLD);
  Session session(MPI_COMM_WORLD, {.threads = 1});
  if (comm.rank() == last(comm)) session.add_sink(nullptr);  // not collective: nothing thrown
  expect_agreed(
      comm, [&] { session.render(step_at(comm, 0.0)); }, ErrorKind::bad_input, last(comm),
      "checking the step", "null sink");
  expect_usable(session, comm, 0.1);
}

}  // namespace
}  // namespace cinesched
