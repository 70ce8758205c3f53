// Every policy, image type, compositor and budget at this rank count: the
// final images equal a single-rank render of the whole scene pixel for
// pixel (imbalanced geometry does not depend on P), the budget is never
// exceeded, and the database on disk is a valid Cinema Spec D.
#include <gtest/gtest.h>
#include <mpi.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <optional>

#include <fmt/format.h>

#include <fstream>
#include <utility>

#include "composite/pixel_kernels.hpp"
#include "policies/policy.hpp"
#include "session/run_job.hpp"
#include "tasks/cinema_database.hpp"
#include "tasks/image_files.hpp"
#include "tasks/policy_plan.hpp"
#include "tasks/subimage_dump.hpp"
#include "tasks/workload_step.hpp"

namespace cinesched {
namespace {

Job small_job(ImageType type) {
  Job job;
  job.workload = parse_workload("imbalanced");
  job.cells = 12;
  job.camera = CameraSetKind::cinema;
  job.images = 7;
  job.width = 48;
  job.height = 40;
  job.type = type;
  return job;
}

// Every rank renders the whole scene alone (P = 1) as the reference.
std::vector<Image> reference_images(const Job& job) {
  tbb::task_arena arena(1);
  const WorkloadStep whole(job, 0, 1);
  std::unique_ptr<Renderer> renderer;
  arena.execute([&] { renderer = std::make_unique<Renderer>(whole.step().mesh); });
  // The colouring as run_job makes it, from the whole scene on one rank.
  const ScalarColouring colouring =
      job.type == ImageType::static_color
          ? job_colouring(job.colouring, whole.step().mesh, Comm(MPI_COMM_SELF))
          : ScalarColouring{};
  std::vector<Image> refs;
  for (int i = 0; i < job.images; ++i) {
    Image img(job.type, job.width, job.height);
    arena.execute([&] { renderer->render(whole.step().views[i], img, colouring); });
    refs.push_back(std::move(img));
  }
  return refs;
}

struct Outcome {
  std::map<int, Image> images;  // what this rank wrote
  nlohmann::ordered_json run;
};

Outcome run_plan(const Job& job, const Policy& policy, const Plan& plan, const Comm& comm,
                 std::vector<Observer*> observers = {}) {
  Outcome out;
  std::mutex m;
  RunOptions options{.policy = std::string(policy.name), .threads = 2};
  options.on_image = [&](int i, const Image& img) {
    std::lock_guard lock(m);
    out.images.emplace(i, img);
  };
  options.observers = std::move(observers);
  out.run = run_job(job, plan, comm, options);
  return out;
}

Outcome run_policy(const Job& job, const Policy& policy, const Comm& comm) {
  return run_plan(job, policy, policy.make_plan(job.plan_request(comm.size())).plan, comm);
}

// What one rank holds by the plan's own sizes, watched from outside the
// scheduler: an item from the start of the task that makes it to the end of
// the last task that reads it (of its maker, if none does), a task's scratch
// while it runs. It shares nothing with the budget's accounting, so a
// scheduler that admitted too much, or released too early, shows here.
class PlanLiveBytes : public Observer {
 public:
  PlanLiveBytes(const Plan& plan, int rank) : plan_(plan), rank_(rank) {
    for (DataId d = 0; d < plan.data().size(); ++d) readers_left_.push_back(plan.consumers(d));
  }
  void on_task_start(const TaskView& view) override {
    std::lock_guard lock(mutex_);
    live_ += view.task.scratch_bytes;
    for (DataId out : view.task.outputs) live_ += here(out);
    peak_ = std::max(peak_, live_);
  }
  void on_task_end(const TaskView& view) override {
    std::lock_guard lock(mutex_);
    live_ -= view.task.scratch_bytes;
    for (DataId in : view.task.inputs) {
      if (plan_.data()[in].rank == rank_ && --readers_left_[in] == 0) live_ -= here(in);
    }
    for (DataId out : view.task.outputs) {
      if (plan_.consumers(out) == 0) live_ -= here(out);
    }
  }
  std::uint64_t peak() const {
    std::lock_guard lock(mutex_);
    return peak_;
  }

 private:
  std::uint64_t here(DataId d) const {
    return plan_.data()[d].rank == rank_ ? plan_.data()[d].bytes : 0;
  }
  const Plan& plan_;
  int rank_;
  std::vector<std::uint32_t> readers_left_;
  mutable std::mutex mutex_;
  std::uint64_t live_ = 0, peak_ = 0;
};

// Images written anywhere: each exactly once over all ranks.
int count_over_ranks(const Comm& comm, int mine) {
  int total = 0;
  MPI_Allreduce(&mine, &total, 1, MPI_INT, MPI_SUM, comm.handle());
  return total;
}

class EveryPolicy : public testing::TestWithParam<std::tuple<std::string, ImageType>> {};

TEST_P(EveryPolicy, MatchesTheSingleRankRenderPixelForPixel) {
  Comm comm(MPI_COMM_WORLD);
  auto [name, type] = GetParam();
  Job job = small_job(type);
  // Static images: coloured by the scalar over its global range (the
  // default), over a range given, and flat.
  std::vector<JobColouring> colourings{JobColouring{}};
  if (type == ImageType::static_color) {
    colourings.push_back({.by_scalar = true,
                          .map = ColourMap::cool_warm,
                          .range = std::array<float, 2>{0.1f, 0.4f}});
    colourings.push_back({.by_scalar = false});
  }
  for (const JobColouring& colouring : colourings) {
    job.colouring = colouring;
    auto refs = reference_images(job);
    for (CompositorKind algorithm :
         {CompositorKind::direct_send, CompositorKind::binary_swap, CompositorKind::radix_k}) {
      job.compositor.algorithm = algorithm;
      Outcome o = run_policy(job, find_policy(name), comm);
      EXPECT_EQ(count_over_ranks(comm, int(o.images.size())), job.images);
      for (auto& [i, img] : o.images) {
        EXPECT_TRUE(img == refs[i])
            << name << " " << to_string(algorithm) << " colour map "
            << (colouring.by_scalar ? to_string(colouring.map) : "flat") << " image " << i
            << " differs from the single-rank render on rank " << comm.rank();
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllPolicies, EveryPolicy,
    testing::Combine(testing::Values("traditional", "render-then-composite", "multi-composite",
                                     "no-gather", "render-composite-overlap", "pipelined",
                                     "adaptive"),
                     testing::Values(ImageType::static_color, ImageType::explorable)),
    [](const auto& info) {
      std::string n =
          std::get<0>(info.param) + "_" + std::string(to_string(std::get<1>(info.param)));
      for (char& c : n) {
        if (c == '-') c = '_';
      }
      return n;
    });

// Budgets from "one image in flight" up: the policy batches, what every
// rank holds stays within the budget, images stay right.
TEST(Budget, IsNeverExceededAndBatchesShrinkWithIt) {
  Comm comm(MPI_COMM_WORLD);
  Job job = small_job(ImageType::static_color);
  auto refs = reference_images(job);
  const std::uint64_t image = job.image_bytes();
  int batched = 0;  // plans of fewer images per batch than the job has
  for (const Policy& policy : policies()) {
    int last_batch = 0;  // at the previous, larger budget
    for (std::uint64_t images_worth : {24u, 10u, 6u}) {
      job.budget_bytes = images_worth * image;
      std::optional<PolicyPlan> p;
      try {
        p = policy.make_plan(job.plan_request(comm.size()));
      } catch (const BudgetError&) {
        // Too small for this policy's shape, refused up front: fine below
        // the largest budget, which holds the whole job several times.
        EXPECT_NE(images_worth, 24u) << policy.name << " refused 24 images' worth";
        continue;
      }
      EXPECT_GE(p->batch_size, 1) << policy.name;
      if (last_batch > 0) {
        EXPECT_LE(p->batch_size, last_batch) << policy.name << " batches grew as the budget shrank";
      }
      last_batch = p->batch_size;
      if (p->batch_size < job.images) ++batched;
      PlanLiveBytes watched(p->plan, comm.rank());
      Outcome o = run_plan(job, policy, p->plan, comm, {&watched});
      for (auto& [i, img] : o.images) EXPECT_TRUE(img == refs[i]) << policy.name << " image " << i;
      // Not the scheduler's peak reservation, which try_reserve keeps within
      // the budget by construction: what the plan says was held.
      EXPECT_LE(watched.peak(), job.budget_bytes) << policy.name << " rank " << comm.rank();
      EXPECT_GT(watched.peak(), 0u);
      if (comm.rank() == 0) {
        for (const auto& r : o.run["per_rank"]) {
          // The bytes the data store really held, at most.
          EXPECT_LE(r["peak_live_bytes"].get<std::uint64_t>(), job.budget_bytes)
              << policy.name << " rank " << r["rank"];
          EXPECT_LE(r["peak_live_bytes"].get<std::uint64_t>(),
                    r["peak_reserved_bytes"].get<std::uint64_t>());
        }
      }
    }
  }
  EXPECT_GT(batched, 0) << "no budget made any policy batch: the test checked no batching";
}

TEST(Budget, BelowOneImageIsRefusedWithBothNumbers) {
  Job job = small_job(ImageType::static_color);
  job.budget_bytes = job.image_bytes() / 2;
  for (const Policy& policy : policies()) {
    try {
      policy.make_plan(job.plan_request(2));
      ADD_FAILURE() << policy.name << " accepted a budget below one image";
    } catch (const BudgetError& e) {
      std::string why = e.what();
      EXPECT_NE(why.find(std::to_string(job.budget_bytes)), std::string::npos) << why;
      EXPECT_NE(why.find(std::to_string(job.image_bytes())), std::string::npos) << why;
    }
  }
}

// --repeat: the warm-up steps run in the same Session and leave nothing in
// what the last step reports (trace, sub-image index); their images are the
// last step's.
TEST(RunJob, WarmStepsLeaveOnlyTheLastStepInTheTraceAndTheDump) {
  Comm comm(MPI_COMM_WORLD);
  Job job = small_job(ImageType::static_color);
  const auto dir = std::filesystem::temp_directory_path() /
                   ("cinesched_warm_test_" + std::to_string(comm.size()));
  if (comm.rank() == 0) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  comm.barrier();
  PolicyPlan p = find_policy("no-gather").make_plan(job.plan_request(comm.size()));
  std::mutex m;
  std::map<int, std::vector<Image>> seen;
  RunOptions options{.policy = "no-gather",
                     .threads = 1,
                     .trace_path = (dir / "trace.json").string(),
                     .subimage_dir = (dir / "dump").string()};
  options.on_image = [&](int i, const Image& img) {
    std::lock_guard lock(m);
    seen[i].push_back(img);
  };
  options.warm_steps = 2;
  run_job(job, p.plan, comm, options);
  comm.barrier();
  for (auto& [view, images] : seen) {
    ASSERT_EQ(images.size(), 3u) << "view " << view;
    EXPECT_TRUE(images[0] == images[2]) << "view " << view;
  }
  if (comm.rank() == 0) {
    std::ifstream in(dir / "trace.json");
    const auto trace = nlohmann::json::parse(in);
    std::size_t records = 0, runs = 0;  // a collective runs, and is recorded, on each of its ranks
    for (const auto& e : trace["traceEvents"]) records += e["ph"] == "X";
    for (const Task& t : p.plan.tasks())
      for (int r = 0; r < comm.size(); ++r) runs += t.runs_on(r);
    EXPECT_EQ(records, runs);
    for (int r = 0; r < comm.size(); ++r) {
      std::ifstream index_file(dir / "dump" / fmt::format("rank{:04d}.json", r));
      EXPECT_EQ(nlohmann::json::parse(index_file)["images"].size(), std::size_t(job.images));
    }
  }
  RunOptions resuming{.policy = "no-gather", .resume_from = dir};
  resuming.warm_steps = 1;
  try {  // refused on every rank together, as the caller's input
    run_job(job, p.plan, comm, resuming);
    ADD_FAILURE() << "warm_steps with resume_from was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::bad_input) << e.what();
    EXPECT_EQ(e.rank(), 0) << e.what();
  }
  comm.barrier();
  if (comm.rank() == 0) std::filesystem::remove_all(dir);
}

// --dump-subimages: every rank's sub-images land on disk with an index, and
// compositing the files (nearest wins, lower rank on ties) gives the image
// the run produced, so other compositors can be compared on the same input.
TEST(SubimageDump, FilesCompositeToTheFinalImages) {
  Comm comm(MPI_COMM_WORLD);
  Job job = small_job(ImageType::explorable);
  auto refs = reference_images(job);
  auto dir = std::filesystem::temp_directory_path() /
             ("cinesched_dump_test_" + std::to_string(comm.size()));
  if (comm.rank() == 0) std::filesystem::remove_all(dir);
  comm.barrier();
  PolicyPlan p = find_policy("traditional").make_plan(job.plan_request(comm.size()));
  RunOptions options{.policy = "traditional", .threads = 1, .subimage_dir = dir.string()};
  run_job(job, p.plan, comm, options);
  comm.barrier();
  if (comm.rank() == 0) {
    for (int i = 0; i < job.images; ++i) {
      Image sum(job.type, job.width, job.height);
      for (int r = comm.size() - 1; r >= 0; --r) {  // lower ranks win ties: apply them last
        std::ifstream in(dir / fmt::format("rank{:04d}.json", r));
        auto index = nlohmann::json::parse(in);
        ASSERT_EQ(index["images"].size(), std::size_t(job.images));
        Image sub = read_subimage(dir / fmt::format("rank{:04d}_image{:04d}.exr", r, i));
        composite_into(pixels_of(sum), pixels_of(std::as_const(sub)), sum.pixels(), sum.planes(),
                       true);
      }
      EXPECT_TRUE(sum == refs[i]) << "image " << i;
    }
    std::filesystem::remove_all(dir);
  }
}

TEST(CinemaDatabase, IsSpecDWithEveryImageOnDisk) {
  Comm comm(MPI_COMM_WORLD);
  for (const char* name : {"traditional", "no-gather"}) {
    Job job = small_job(ImageType::static_color);
    auto dir = std::filesystem::temp_directory_path() /
               ("cinesched_db_test_" + std::string(name) + "_" + std::to_string(comm.size()));
    job.out = dir / "db.cdb";
    Outcome o = run_policy(job, find_policy(name), comm);
    if (comm.rank() != 0) continue;
    ASSERT_TRUE(std::filesystem::exists(job.out / "run.json"));
    // Staging (db.cdb.partial-<pid>-XXXXXX) and the lock go with the run.
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      EXPECT_EQ(entry.path().filename(), "db.cdb") << "the run left " << entry.path();
    }
    CinemaTable t = read_cinema_csv(job.out / "data.csv");
    ASSERT_EQ(t.columns, (std::vector<std::string>{"image", "phi", "theta", "FILE"}));
    ASSERT_EQ(t.rows.size(), std::size_t(job.images));
    for (const auto& row : t.rows) {
      EXPECT_NE(row[1].find('.'), std::string::npos) << "phi without a decimal point";
      EXPECT_NE(row[2].find('.'), std::string::npos) << "theta without a decimal point";
      Image back = read_image_file(job.out / row[3], job.type);
      EXPECT_EQ(back.width(), job.width);
      EXPECT_EQ(back.height(), job.height);
    }
    if (o.images.count(0)) {  // rank 0 wrote image 0 in both policies
      Image back = read_image_file(job.out / t.rows[0][3], job.type);
      EXPECT_TRUE(
          std::equal(back.plane(0).begin(), back.plane(0).end(), o.images.at(0).plane(0).begin()));
    }
    std::filesystem::remove_all(dir);
  }
}

}  // namespace
}  // namespace cinesched
