// The Session as an in situ host uses it, under mpiexec: host triangles per
// rank across time steps, a Cinema database with a time column, images
// identical to a single-rank render, and every failure an Error on every
// rank after which the next step still works.
#include <gtest/gtest.h>
#include <mpi.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "policies/policy.hpp"
#include "render/decomposition.hpp"
#include "render/mesh_file.hpp"
#include "render/normal_encoding.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"
#include "runtime/trace.hpp"
#include "session/session.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/cinema_sink.hpp"
#include "tasks/image_files.hpp"
#include "tasks/image_pool.hpp"
#include "tests/session_scene.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

using namespace session_scene;

constexpr int kViews = 6;

StepInput step_of(const TriangleMesh& mesh, double time, ImageType type) {
  return scene_step(mesh, kViews, time, type);
}

// A scratch directory every rank agrees on, made empty by rank 0.
fs::path scratch(const Comm& comm, const std::string& name) {
  fs::path dir = fs::temp_directory_path() /
                 ("cinesched_session_test_" + std::to_string(comm.size()) + "_" + name);
  if (comm.rank() == 0) {
    fs::remove_all(dir);
    fs::remove_all(dir.string() + ".lock");
  }
  MPI_Barrier(comm.handle());
  return dir;
}

struct Collected {
  std::mutex mutex;
  std::map<std::pair<double, int>, Image> images;  // by (time, view)
};

std::shared_ptr<ImageSink> collect(Collected& into) {
  return callback_sink([&into](const ImageEvent& e) {
    std::lock_guard lock(into.mutex);
    into.images.emplace(std::pair{e.step.time, e.view}, e.image);
  });
}

int sum_over(const Comm& comm, int mine) {
  int total = 0;
  MPI_Allreduce(&mine, &total, 1, MPI_INT, MPI_SUM, comm.handle());
  return total;
}

class EveryPolicy : public testing::TestWithParam<std::tuple<std::string, ImageType>> {};

TEST_P(EveryPolicy, HostGeometryOverThreeStepsMatchesTheSingleRankRender) {
  Comm comm(MPI_COMM_WORLD);
  const auto [policy, type] = GetParam();
  const TriangleMesh whole = whole_scene(), mine = my_part(whole, comm);
  const auto limit_before =
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  TraceRecorder trace;
  Session session(MPI_COMM_WORLD,
                  {.policy = find_policy(policy), .threads = 2, .observers = {&trace}});
  Collected got;
  session.add_sink(collect(got));
  const fs::path db = scratch(comm, policy + "_" + std::string(to_string(type)));
  session.add_sink(std::make_shared<CinemaSink>(db));
  for (int s = 0; s < 3; ++s) {
    StepInput step = step_of(mine, 0.5 * s, type);
    step.geometry_changed = s == 0;
    trace.clear();
    StepReport report = session.render(step);
    EXPECT_EQ(report.images, kViews);
    EXPECT_EQ(report.plan_reused, s > 0);
    if (s > 0) {
      EXPECT_EQ(report.bvh_seconds, 0.0) << "the BVH was rebuilt for unchanged geometry";
    }
    // The composites' wall time, split into running and waiting for a core.
    const RankStepFigures& local = report.local;
    EXPECT_GE(local.composite_wait_seconds, 0.0);
    EXPECT_NEAR(local.composite_seconds + local.composite_wait_seconds,
                trace.seconds_of("composite") + trace.seconds_of("multi_composite"), 1e-9);
    if (trace.seconds_of("composite") + trace.seconds_of("multi_composite") > 0) {
      EXPECT_GT(local.composite_seconds, 0.0);
    }
    EXPECT_GE(report.composite_seconds, local.composite_seconds);  // the slowest rank's
    EXPECT_GE(report.composite_wait_seconds, local.composite_wait_seconds);
  }
  EXPECT_EQ(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism),
            limit_before);

  // Each image exactly once over the ranks, equal to the whole-scene render.
  EXPECT_EQ(sum_over(comm, int(got.images.size())), 3 * kViews);
  const std::vector<Image> ref = reference_images(whole, step_of(whole, 0, type));
  for (const auto& [key, image] : got.images)
    EXPECT_TRUE(image == ref.at(key.second)) << key.second;

  if (comm.rank() == 0) {
    const CinemaTable table = read_cinema_csv(db / "data.csv");  // checks every FILE exists
    EXPECT_EQ(table.columns,
              (std::vector<std::string>{"time", "cycle", "view", "phi", "theta", "FILE"}));
    ASSERT_EQ(table.rows.size(), std::size_t(3 * kViews));
    EXPECT_EQ(table.rows.back()[0], "1.0");
    const Image last = read_image_file(db / table.rows.back()[5], type);
    if (type == ImageType::static_color) {  // a PNG holds the colour plane only
      EXPECT_TRUE(std::ranges::equal(last.plane(0), ref.back().plane(0)));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Session, EveryPolicy,
    testing::Combine(testing::Values("traditional", "render-then-composite", "multi-composite",
                                     "no-gather", "render-composite-overlap", "pipelined"),
                     testing::Values(ImageType::static_color, ImageType::explorable)),
    [](const auto& info) {
      std::string name =
          std::get<0>(info.param) + "_" + std::string(to_string(std::get<1>(info.param)));
      for (char& c : name) c = c == '-' ? '_' : c;
      return name;
    });

// The scalar colours static images: with the scalar some pixels are bluer
// than red (the ramp's low end), without it every pixel is the base colour
// shaded (red >= green >= blue).
TEST(Session, TheScalarColoursStaticImages) {
  const TriangleMesh whole = whole_scene();
  TriangleMesh plain = whole;
  plain.scalars.clear();
  auto bluish_pixels = [&](const TriangleMesh& m) {
    tbb::task_arena arena(1);
    std::unique_ptr<Renderer> r;
    arena.execute([&] { r = std::make_unique<Renderer>(m); });
    StepInput step = step_of(m, 0, ImageType::static_color);
    step.colouring.enabled = !m.scalars.empty();
    Image img(ImageType::static_color, kWidth, kHeight);
    arena.execute([&] { r->render(step.views[0], img, step.colouring); });
    int bluish = 0, hits = 0;
    for (std::uint32_t c : img.plane(0)) {
      if (c == 0) continue;
      ++hits;
      bluish += ((c >> 16) & 0xFF) > (c & 0xFF);
    }
    EXPECT_GT(hits, 100);
    return bluish;
  };
  EXPECT_GT(bluish_pixels(whole), 20);
  EXPECT_EQ(bluish_pixels(plain), 0);
}

// The Session's images come back to its pool and are handed out again,
// memory and all, within the pool's limit; a shared image returns itself.
TEST(ImagePool, RecyclesImageMemoryWithinItsLimit) {
  const std::size_t one = image_bytes(ImageType::static_color, 64, 32);
  ImagePool pool(2 * one);
  Image a = pool.take(ImageType::static_color, 64, 32);
  const float* memory = a.depth().data();
  a.depth()[5] = 1.0f;
  pool.give(std::move(a));
  EXPECT_EQ(pool.kept_bytes(), one);
  Image b = pool.take(ImageType::static_color, 64, 32);
  EXPECT_EQ(b.depth().data(), memory) << "a fresh image instead of the kept one";
  EXPECT_EQ(b.depth()[5], kBackgroundDepth) << "a recycled image must come back as background";
  EXPECT_EQ(pool.kept_bytes(), 0u);
  { std::shared_ptr<Image> shared = pool.share(std::move(b)); }
  EXPECT_EQ(pool.kept_bytes(), one);
  for (int k = 0; k < 3; ++k) pool.give(Image(ImageType::static_color, 64, 32));
  EXPECT_EQ(pool.kept_bytes(), 2 * one) << "the limit was not kept";
  pool.set_limit(0);
  EXPECT_EQ(pool.kept_bytes(), 0u);
}

// A sink that throws on one rank in step 1: every rank gets the same
// Error, the database keeps step 0 only, and step 2 works.
TEST(Session, AThrowingCallbackIsOneErrorEverywhereAndTheNextStepWorks) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  const fs::path db = scratch(comm, "callback_throws");
  session.add_sink(std::make_shared<CinemaSink>(db));
  // The highest rank that owns an image (no-gather: image i on rank i mod P).
  const int victim = std::min(comm.size(), kViews) - 1;
  std::atomic<int> delivered{0};
  std::vector<std::pair<std::int64_t, bool>> outcomes;  // (step, succeeded), calling thread only
  session.add_sink(callback_sink(
      [&](const ImageEvent& e) {
        if (e.step.index == 1 && comm.rank() == victim)
          throw std::runtime_error("host callback threw");
        ++delivered;
      },
      [&](const StepInfo& step, bool succeeded) { outcomes.emplace_back(step.index, succeeded); }));
  session.render(step_of(mine, 0.0, ImageType::static_color));
  try {
    session.render(step_of(mine, 1.0, ImageType::static_color));
    ADD_FAILURE() << "the step succeeded although the callback threw";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), victim);
    EXPECT_EQ(e.message(), "host callback threw");
    // The host's words: the views and the step, not the plan's task name.
    EXPECT_TRUE(e.task().starts_with("delivering the images of view")) << e.task();
    EXPECT_NE(e.task().find("of step 1 (cycle 10, time 1)"), std::string::npos) << e.task();
  }
  // Every rank heard that step 0 succeeded and step 1 failed, the victim's
  // peers although their own callbacks had taken step 1's images.
  EXPECT_EQ(outcomes, (std::vector<std::pair<std::int64_t, bool>>{{0, true}, {1, false}}));
  if (comm.rank() == 0) {
    EXPECT_EQ(read_cinema_csv(db / "data.csv").rows.size(), std::size_t(kViews));
    for (const auto& entry : fs::directory_iterator(db.parent_path())) {
      EXPECT_EQ(entry.path().filename().string().find(db.filename().string() + ".partial"),
                std::string::npos)
          << "the failed step left " << entry.path();
    }
  }
  StepReport ok = session.render(step_of(mine, 2.0, ImageType::static_color));
  EXPECT_EQ(ok.images, kViews);
  if (comm.rank() == 0) {
    const CinemaTable table = read_cinema_csv(db / "data.csv");
    ASSERT_EQ(table.rows.size(), std::size_t(2 * kViews));
    EXPECT_EQ(table.rows.front()[0], "0.0");
    EXPECT_EQ(table.rows.back()[0], "2.0");
  }
}

// A write that fails as on a full disk (the file size limit, EFBIG) on one
// rank: the same Error everywhere, the database keeps the last good step,
// and once there is room again the next step is written.
TEST(Session, AFailedImageWriteIsOneErrorEverywhereAndTheDatabaseSurvives) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  const fs::path db = scratch(comm, "write_fails");
  session.add_sink(std::make_shared<CinemaSink>(db));
  session.render(step_of(mine, 0.0, ImageType::static_color));
  const int victim = std::min(comm.size(), kViews) - 1;  // owns image `victim`
  rlimit saved{};
  getrlimit(RLIMIT_FSIZE, &saved);
  auto old_handler = std::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of a signal
  if (comm.rank() == victim) {
    rlimit tiny = saved;
    tiny.rlim_cur = 16;  // bytes: no PNG fits
    setrlimit(RLIMIT_FSIZE, &tiny);
  }
  try {
    session.render(step_of(mine, 1.0, ImageType::static_color));
    ADD_FAILURE() << "the step succeeded although a write failed";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), victim);
    EXPECT_NE(e.message().find("cannot write"), std::string::npos) << e.message();
  }
  setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  if (comm.rank() == 0) {
    EXPECT_EQ(read_cinema_csv(db / "data.csv").rows.size(), std::size_t(kViews));
  }
  session.render(step_of(mine, 2.0, ImageType::static_color));
  if (comm.rank() == 0) {
    EXPECT_EQ(read_cinema_csv(db / "data.csv").rows.size(), std::size_t(2 * kViews));
  }
}

// A bad mesh on rank 0 only (a NaN vertex, which would crash Embree): the
// same Error everywhere before anything renders; the next step works.
TEST(Session, ABadMeshOnOneRankIsOneErrorEverywhere) {
  Comm comm(MPI_COMM_WORLD);
  TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("traditional"), .threads = 1});
  std::atomic<int> delivered{0};
  session.add_sink(callback_sink([&](const ImageEvent&) { ++delivered; }));
  TriangleMesh bad = mine;
  if (comm.rank() == 0) {
    if (bad.positions.empty())
      bad.positions = {0, 0, 0}, bad.indices = {0, 0, 0}, bad.scalars = {0};
    bad.positions[0] = std::nanf("");
  }
  try {
    session.render(step_of(bad, 0.0, ImageType::static_color));
    ADD_FAILURE() << "a NaN vertex was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), 0);
    EXPECT_EQ(e.task(), "building the BVH");
    EXPECT_NE(e.message().find("not finite"), std::string::npos) << e.message();
  }
  EXPECT_EQ(delivered.load(), 0);
  session.render(step_of(mine, 1.0, ImageType::static_color));
  EXPECT_EQ(sum_over(comm, delivered.load()), kViews);
}

// Bad shapes get an Error on every rank, not a hang: an image size of zero
// on the last rank (any rank count), and, with two ranks or more, ranks
// that pass different views.
TEST(Session, BadOrDisagreeingShapesAreRefusedOnEveryRank) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  const int last = comm.size() - 1;
  StepInput bad = step_of(mine, 0.0, ImageType::static_color);
  if (comm.rank() == last) bad.width = 0;
  try {
    session.render(bad);
    ADD_FAILURE() << "an image width of 0 was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), last);
    EXPECT_EQ(e.task(), "checking the step");
    EXPECT_EQ(e.kind(), ErrorKind::bad_input);
  }
  StepInput step = step_of(mine, 0.0, ImageType::static_color);
  if (comm.size() > 1 && comm.rank() == 1) step.views.pop_back();
  try {
    session.render(step);
    EXPECT_EQ(comm.size(), 1) << "ranks with different views were accepted";
  } catch (const Error& e) {
    EXPECT_GT(comm.size(), 1) << e.what();
    EXPECT_EQ(e.rank(), 1);
    EXPECT_EQ(e.kind(), ErrorKind::bad_input);
  }
}

// A step whose images cannot fit a rank's memory is refused up front on
// every rank, as bad input naming the size, before anything is allocated
// for them (64 views of 16384^2 held at once: 128 GiB per rank); the
// Session then renders the next step.
TEST(Session, AStepBeyondTheNodesMemoryIsRefusedOnEveryRankBeforeItRenders) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("render-then-composite"), .threads = 1});
  StepInput huge = step_of(mine, 0.0, ImageType::static_color);
  huge.width = huge.height = 16384;
  huge.views = make_views(CameraSetKind::cinema, 64, kBounds, huge.width, huge.height);
  try {
    session.render(huge);
    ADD_FAILURE() << "64 images of 16384x16384 were accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::bad_input);
    EXPECT_EQ(e.task(), "checking the step's memory");
    EXPECT_NE(e.message().find("16384x16384 static images: the plan holds"), std::string::npos)
        << e.what();
    // The same Error on every rank.
    EXPECT_EQ(broadcast_string(comm, e.what()), e.what());
  }
  const StepReport report = session.render(step_of(mine, 0.1, ImageType::static_color));
  EXPECT_EQ(report.images, kViews);
}

// Time-budget mode: a budget every view fits renders them all; half of
// what that step took renders fewer (at least one), the same number on
// every rank, predicted within the budget; a budget nothing fits, one.
TEST(Session, ATimeBudgetRendersThePrefixOfViewsThatFits) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  std::atomic<int> delivered{0};
  session.add_sink(callback_sink([&](const ImageEvent&) { ++delivered; }));
  StepInput step = step_of(mine, 0.0, ImageType::static_color);
  step.views = make_views(CameraSetKind::cinema, 24, kBounds, kWidth, kHeight);

  step.time_budget_seconds = 1e6;
  const StepReport all = session.render(step);  // also measures every view
  EXPECT_EQ(all.images, 24);
  EXPECT_EQ(all.views_requested, 24);
  EXPECT_GT(all.predicted_seconds, 0.0) << "no prediction was made for the budgeted step";
  // The collectives' rates: this machine's, fitted to the step just run
  // (one rank composites nothing, so there the preset stays, named).
  if (comm.size() > 1) {
    EXPECT_NE(all.cost_network.find("fitted to this Session's last measured step"),
              std::string::npos)
        << all.cost_network;
  } else {
    EXPECT_NE(all.cost_network.find("shared-memory preset (rates fitted on the development"),
              std::string::npos)
        << all.cost_network;
  }
  // The one share the Session assumes rather than measures, said as such.
  EXPECT_NE(all.cost_network.find("takes 0.5 of a core (assumed"), std::string::npos)
      << all.cost_network;

  // The model, scaled to that step, predicts 24 views to take what it took.
  step.geometry_changed = false;
  step.time_budget_seconds = all.seconds / 2;
  delivered = 0;
  const StepReport r = session.render(step);
  EXPECT_GE(r.images, 1);
  EXPECT_LT(r.images, 24) << "half the time of 24 views was predicted to fit 24";
  EXPECT_LE(r.predicted_seconds, all.seconds / 2);
  EXPECT_EQ(sum_over(comm, delivered.load()), r.images);
  int lo = 0, hi = 0;
  MPI_Allreduce(&r.images, &lo, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(&r.images, &hi, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_EQ(lo, hi);

  step.time_budget_seconds = 1e-9;
  EXPECT_EQ(session.render(step).images, 1);
}

// The report says what the step's composites took, the same on every
// rank: on one node, in place under auto (C(i) per view; MC then a gather
// for multi-composite on 2 to 6 ranks), as messages when asked, and as
// messages under auto when any one rank has a memory budget (no arena for
// any rank). A step whose images outgrow the arena makes a bigger one, so
// that it still composites in place, and its images are those of the
// unlimited message path.
TEST(Session, TheReportSaysWhatItsCompositesTook) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh whole = whole_scene(), mine = my_part(whole, comm);
  const int P = comm.size();
  auto same_everywhere = [&](const StepReport& r) {
    int mine_[3] = {r.composites_in_place, r.composites_as_messages, r.gathers_in_place};
    int lo[3], hi[3];
    MPI_Allreduce(mine_, lo, 3, MPI_INT, MPI_MIN, comm.handle());
    MPI_Allreduce(mine_, hi, 3, MPI_INT, MPI_MAX, comm.handle());
    return std::equal(lo, lo + 3, hi);
  };
  {
    Session session(MPI_COMM_WORLD, {.policy = find_policy("traditional"), .threads = 1});
    StepInput step = step_of(mine, 0.0, ImageType::static_color);
    const StepReport r = session.render(step);
    EXPECT_EQ(r.composite_transport_used, "shared");
    EXPECT_EQ(r.composites_in_place, kViews);
    EXPECT_EQ(r.composites_as_messages, 0);
    EXPECT_TRUE(same_everywhere(r));
    // Four times the pixels: more than the arena made for the first step.
    const int w = 2 * kWidth, h = 2 * kHeight;
    step.views = make_views(CameraSetKind::cinema, kViews, kBounds, w, h);
    step.width = w;
    step.height = h;
    step.geometry_changed = false;
    Collected got;
    session.add_sink(collect(got));
    const StepReport bigger = session.render(step);
    EXPECT_EQ(bigger.composite_transport_used, "shared") << "a grown step fell back to messages";
    EXPECT_EQ(bigger.composites_in_place, kViews);
    const std::vector<Image> ref = reference_images(whole, step);
    EXPECT_EQ(sum_over(comm, int(got.images.size())), kViews);
    for (const auto& [key, image] : got.images)
      EXPECT_TRUE(image == ref.at(key.second)) << "view " << key.second;
  }
  {
    Session session(MPI_COMM_WORLD, {.policy = find_policy("multi-composite"), .threads = 1});
    const StepReport r = session.render(step_of(mine, 0.0, ImageType::static_color));
    EXPECT_EQ(r.composite_transport_used, "shared");
    EXPECT_EQ(r.composites_in_place, 1);
    // With fewer images than ranks MC sends every part to rank 0 itself.
    EXPECT_EQ(r.gathers_in_place, P > 1 && P <= kViews ? 1 : 0);
    EXPECT_EQ(r.composites_as_messages + r.gathers_as_messages, 0);
  }
  for (const bool budget_on_one_rank : {false, true}) {
    SessionOptions options{.policy = find_policy("no-gather"), .threads = 1};
    if (budget_on_one_rank) {
      if (comm.rank() == P - 1) options.budget_bytes = std::uint64_t(1) << 30;
    } else {
      options.compositor.transport = CompositeTransport::messages;
    }
    Session session(MPI_COMM_WORLD, options);
    const StepReport r = session.render(step_of(mine, 0.0, ImageType::static_color));
    EXPECT_EQ(r.composite_transport_used, "messages") << budget_on_one_rank;
    EXPECT_EQ(r.composites_as_messages, 1);
    EXPECT_EQ(r.composites_in_place, 0);
    EXPECT_TRUE(same_everywhere(r));
  }
}

// 'shared' under a memory budget on any one rank is refused when the
// Session starts, on every rank alike, naming the transport.
TEST(Session, SharedUnderABudgetIsRefusedWhenTheSessionStarts) {
  Comm comm(MPI_COMM_WORLD);
  SessionOptions options{.policy = find_policy("no-gather"), .threads = 1};
  options.compositor.transport = CompositeTransport::shared;
  if (comm.rank() == comm.size() - 1) options.budget_bytes = std::uint64_t(1) << 30;
  try {
    Session session(MPI_COMM_WORLD, options);
    ADD_FAILURE() << "transport shared under a budget was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.rank(), comm.size() - 1);
    EXPECT_EQ(e.kind(), ErrorKind::bad_input);
    EXPECT_NE(std::string(e.what()).find("'shared' needs an unlimited memory budget"),
              std::string::npos)
        << e.what();
  }
}

// The Session's model (time budgets, learning policies) costs the
// composites on the transport they took, as replay does: in place at the
// scan rate fitted to its own in-place step, or as messages; and says so.
TEST(Session, TheCostModelComposesOnTheTransportTheStepTook) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  for (const CompositeTransport transport :
       {CompositeTransport::automatic, CompositeTransport::messages}) {
    SessionOptions options{.policy = find_policy("no-gather"), .threads = 1};
    options.compositor.transport = transport;
    Session session(MPI_COMM_WORLD, options);
    StepInput step = step_of(mine, 0.0, ImageType::static_color);
    step.time_budget_seconds = 1e6;
    const StepReport r = session.render(step);
    const bool in_place = transport == CompositeTransport::automatic;
    EXPECT_EQ(r.composite_transport_used, in_place ? "shared" : "messages");
    const std::string said =
        in_place ? "composites modelled in place (every rank scans its share of the batch's "
                   "drawn pixels"
                 : "composites modelled as messages: 1 of the last measured step's 1 "
                   "composite calls ran so";
    EXPECT_NE(r.cost_network.find(said), std::string::npos) << r.cost_network;
    if (comm.size() > 1) {
      EXPECT_NE(r.cost_network.find("fitted to this Session's last measured step"),
                std::string::npos)
          << r.cost_network;
    }
    // The next step is predicted on that model: within the budget it is
    // given, every view fits.
    step.geometry_changed = false;
    const StepReport next = session.render(step);
    EXPECT_EQ(next.images, kViews);
    EXPECT_GT(next.predicted_seconds, 0.0);
  }
}

// adaptive in a Session plans each step from what the last one measured.
TEST(Session, AdaptiveLearnsFromThePreviousStep) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("adaptive"), .threads = 1});
  StepInput step = step_of(mine, 0.0, ImageType::static_color);
  const StepReport first = session.render(step);
  step.geometry_changed = false;
  const StepReport second = session.render(step);
  EXPECT_FALSE(first.plan_reused);
  EXPECT_EQ(first.plan_costs, "estimated");
  EXPECT_FALSE(second.plan_reused) << "adaptive did not replan from the measured step";
  EXPECT_EQ(second.plan_costs, "measured") << "adaptive's second plan ignored the first step";
  EXPECT_NE(second.policy, "adaptive");
  EXPECT_NO_THROW(find_policy(second.policy));
  EXPECT_EQ(second.images, kViews);
}

// Under a budget of eight images per rank (one image in flight needs five:
// itself and the compositor's scratch) the policies that can batch do,
// what each rank held stays within the budget (the reservation and the
// bytes the data store really held), and the images are those of the
// unlimited run.
TEST(Session, ABudgetIsNeverExceededAndTheImagesStayTheSame) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh whole = whole_scene(), mine = my_part(whole, comm);
  for (ImageType type : {ImageType::static_color, ImageType::explorable}) {
    const std::vector<Image> ref = reference_images(whole, step_of(whole, 0, type));
    const std::uint64_t budget = 8 * image_bytes(type, kWidth, kHeight);
    int batched = 0;  // policies whose batches were fewer than the views
    for (const char* policy : {"render-then-composite", "multi-composite", "no-gather",
                               "render-composite-overlap", "pipelined"}) {
      Session session(MPI_COMM_WORLD,
                      {.policy = find_policy(policy), .threads = 2, .budget_bytes = budget});
      Collected got;
      session.add_sink(collect(got));
      for (int s = 0; s < 2; ++s) {
        StepInput step = step_of(mine, 0.5 * s, type);
        step.geometry_changed = s == 0;
        const StepReport r = session.render(step);
        EXPECT_EQ(r.images, kViews) << policy;
        EXPECT_LE(r.peak_reserved_bytes, budget) << policy;
        EXPECT_LE(r.local.peak_reserved_bytes, budget) << policy << " rank " << comm.rank();
        EXPECT_LE(r.local.peak_live_bytes, budget) << policy << " rank " << comm.rank();
        EXPECT_GT(r.local.peak_live_bytes, 0u) << policy;
        batched += s == 0 && r.batch_size < kViews;
      }
      EXPECT_EQ(sum_over(comm, int(got.images.size())), 2 * kViews) << policy;
      for (const auto& [key, image] : got.images)
        EXPECT_TRUE(image == ref.at(key.second)) << policy << " view " << key.second;
    }
    EXPECT_GE(batched, 3) << "the budget made too few policies batch: it was not tested";
  }
}

// A plan refused on one rank only (a budget below one image there): every
// rank throws the same Error, naming that rank and its reason with both
// numbers, before anything renders; the other ranks' plans are not run.
TEST(Session, APlanRefusedOnOneRankIsOneErrorEverywhereWithItsReason) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  const int victim = std::min(1, comm.size() - 1);
  const std::uint64_t image = image_bytes(ImageType::static_color, kWidth, kHeight);
  const std::uint64_t budget = comm.rank() == victim ? image / 2 : kUnlimitedBytes;
  Session session(MPI_COMM_WORLD,
                  {.policy = find_policy("no-gather"), .threads = 1, .budget_bytes = budget});
  std::atomic<int> delivered{0};
  session.add_sink(callback_sink([&](const ImageEvent&) { ++delivered; }));
  for (int attempt = 0; attempt < 2; ++attempt) {  // and again: still one Error, no hang
    try {
      session.render(step_of(mine, attempt, ImageType::static_color));
      ADD_FAILURE() << "a budget of half an image on rank " << victim << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.rank(), victim) << e.what();
      EXPECT_EQ(e.kind(), ErrorKind::bad_input) << e.what();
      EXPECT_NE(e.message().find(std::to_string(image / 2)), std::string::npos) << e.what();
      EXPECT_NE(e.message().find(std::to_string(image)), std::string::npos) << e.what();
      EXPECT_EQ(e.message().find("another rank"), std::string::npos) << e.what();
      // The same words on every rank: rank 0 compares its text with each rank's.
      const std::string text = e.what();
      int length = int(text.size()), longest = 0;
      MPI_Allreduce(&length, &longest, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
      std::string padded = text;
      padded.resize(std::size_t(longest) + 1, '\0');
      std::string first = padded;
      MPI_Bcast(first.data(), longest + 1, MPI_CHAR, 0, MPI_COMM_WORLD);
      EXPECT_EQ(padded, first) << "rank " << comm.rank() << " threw another Error";
    }
  }
  EXPECT_EQ(sum_over(comm, delivered.load()), 0);
}

// Steps of an equal time are refused as bad input on every rank, with the
// database kept as it was; a time one ulp apart is a step of its own, and
// data.csv reads back both times exactly.
TEST(Session, StepsOfEqualTimeAreRefusedAndNearlyEqualOnesKeptApart) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh mine = my_part(whole_scene(), comm);
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  const fs::path db = scratch(comm, "equal_times");
  session.add_sink(std::make_shared<CinemaSink>(db));
  const double t0 = 0.1, t1 = std::nextafter(0.1, 1.0);
  StepInput step = step_of(mine, t0, ImageType::static_color);
  step.cycle = 1;
  session.render(step);
  step.geometry_changed = false;
  step.cycle = 2;  // a new cycle at the same time
  try {
    session.render(step);
    ADD_FAILURE() << "a second step at time 0.1 was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::bad_input) << e.what();
    EXPECT_NE(e.message().find("time 0.1 is in the database"), std::string::npos) << e.what();
  }
  if (comm.rank() == 0) {
    EXPECT_EQ(read_cinema_csv(db / "data.csv").rows.size(), std::size_t(kViews));
  }
  step.time = t1;
  const StepReport r = session.render(step);
  EXPECT_EQ(r.images, kViews);
  if (comm.rank() == 0) {
    const CinemaTable table = read_cinema_csv(db / "data.csv");
    ASSERT_EQ(table.rows.size(), std::size_t(2 * kViews));
    std::set<std::string> texts;
    for (std::size_t k = 0; k < table.rows.size(); ++k) {
      EXPECT_EQ(std::stod(table.rows[k][0]), k < std::size_t(kViews) ? t0 : t1) << k;
      texts.insert(table.rows[k][0]);
    }
    EXPECT_EQ(texts.size(), 2u) << "two times one ulp apart were written alike";
  }
}

// Explorable images from the Session hold the scene's values, not just
// files: a square in z = 0 (scalar = x, split over the ranks by x) seen
// head-on from z = 3. Each hit pixel's depth is the distance along its ray
// to the plane, its scalar the x where the ray meets it, its normal +z;
// background holds zero payload; the database's EXR reads back equal.
TEST(Session, ExplorableImagesHoldTheDepthScalarAndNormalOfTheScene) {
  Comm comm(MPI_COMM_WORLD);
  const float x0 = -1.0f + 2.0f * float(comm.rank()) / float(comm.size());
  const float x1 = -1.0f + 2.0f * float(comm.rank() + 1) / float(comm.size());
  TriangleMesh square;
  square.positions = {x0, -0.5f, 0, x1, -0.5f, 0, x1, 0.5f, 0, x0, 0.5f, 0};
  square.indices = {0, 1, 2, 0, 2, 3};
  square.scalars = {x0, x1, x1, x0};
  const int w = 64, h = 48;
  View head_on;
  head_on.camera = {
      .position = {0, 0, 3}, .direction = {0, 0, -1}, .up = {0, 1, 0}, .fov_y_degrees = 45};
  Session session(MPI_COMM_WORLD, {.policy = find_policy("no-gather"), .threads = 1});
  Collected got;
  session.add_sink(collect(got));
  const fs::path db = scratch(comm, "explorable_values");
  session.add_sink(std::make_shared<CinemaSink>(db));
  StepInput step;
  step.mesh = square.view();
  step.views = {head_on};
  step.type = ImageType::explorable;
  step.width = w;
  step.height = h;
  session.render(step);
  ASSERT_EQ(sum_over(comm, int(got.images.size())), 1);
  if (got.images.empty()) return;
  const Image& image = got.images.begin()->second;
  const double tan_half = std::tan(22.5 * 3.14159265358979 / 180), aspect = double(w) / h;
  int hits = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t p = std::size_t(y) * w + x;
      // The pixel's ray direction (a, b, -1): it meets z = 0 at 3 (a, b).
      const double a = (2.0 * (x + 0.5) / w - 1.0) * tan_half * aspect;
      const double b = (1.0 - 2.0 * (y + 0.5) / h) * tan_half;
      const bool inside = std::abs(3 * a) < 0.99 && std::abs(3 * b) < 0.49;
      const bool outside = std::abs(3 * a) > 1.01 || std::abs(3 * b) > 0.51;
      const float depth = image.depth()[p];
      if (outside) {
        EXPECT_EQ(depth, kBackgroundDepth) << x << "," << y;
        EXPECT_EQ(image.plane(0)[p] | image.plane(1)[p] | image.plane(2)[p], 0u) << x << "," << y;
      }
      if (!inside) continue;
      ++hits;
      EXPECT_NEAR(depth, 3 * std::sqrt(a * a + b * b + 1), 1e-4) << x << "," << y;
      EXPECT_NEAR(image.scalar(x, y), 3 * a, 1e-4) << x << "," << y;
      const Vec3 n = decode_octahedral(
          {std::bit_cast<float>(image.plane(1)[p]), std::bit_cast<float>(image.plane(2)[p])});
      EXPECT_NEAR(n.z, 1.0f, 1e-5) << "the normal does not face the camera at " << x << "," << y;
    }
  }
  EXPECT_GT(hits, w * h / 5);  // the square covers about a quarter of the image
  const CinemaTable table = read_cinema_csv(db / "data.csv");
  ASSERT_EQ(table.rows.size(), 1u);
  const Image back = read_image_file(db / table.rows[0].back(), ImageType::explorable);
  // Depth and scalar as floats; normals as the file's (maybe half) floats.
  EXPECT_TRUE(std::ranges::equal(back.depth(), image.depth()));
  EXPECT_TRUE(std::ranges::equal(back.plane(0), image.plane(0)));
  for (std::size_t p = 0; p < back.pixels(); ++p) {
    if (back.depth()[p] == kBackgroundDepth) continue;
    const Vec3 n = decode_octahedral(
        {std::bit_cast<float>(back.plane(1)[p]), std::bit_cast<float>(back.plane(2)[p])});
    EXPECT_NEAR(n.z, 1.0f, 1e-3) << "the file's normal at pixel " << p;
  }
}

}  // namespace
}  // namespace cinesched
