// The Session under the MPI thread level a host chose (argv[1]: single,
// funneled, serialized or multiple) and however mpiexec bound the rank:
// every policy renders the images a single-rank render of the whole scene
// gives, and no MPI call breaks the level's rule. The rule is checked on
// every call the library makes: this executable defines those MPI
// functions (the MPI profiling interface), which forward to PMPI_*.
//   single, funneled: every call from the thread that initialised MPI;
//   serialized: never two calls at once.
#include <gtest/gtest.h>
#include <mpi.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>

#include "policies/policy.hpp"
#include "render/decomposition.hpp"
#include "render/mesh_file.hpp"
#include "render/renderer.hpp"
#include "render/workload.hpp"
#include "session/session.hpp"
#include "tests/session_scene.hpp"

namespace {

int g_level = MPI_THREAD_MULTIPLE;
std::thread::id g_main;
std::atomic<int> g_in_call{0};
std::atomic<long> g_calls{0}, g_off_main{0}, g_concurrent{0};
bool g_bound = false;  // argv[2] "bound": mpiexec bound each rank to one core

// Checks the level's rule for one call, for as long as it lasts.
struct Call {
  Call() {
    ++g_calls;
    if (g_level < MPI_THREAD_SERIALIZED && std::this_thread::get_id() != g_main) ++g_off_main;
    if (g_in_call.fetch_add(1) > 0 && g_level < MPI_THREAD_MULTIPLE) ++g_concurrent;
  }
  ~Call() { --g_in_call; }
};

}  // namespace

extern "C" {
int MPI_Allreduce(const void* s, void* r, int n, MPI_Datatype t, MPI_Op op, MPI_Comm c) {
  Call call;
  return PMPI_Allreduce(s, r, n, t, op, c);
}
int MPI_Allgather(const void* s, int sn, MPI_Datatype st, void* r, int rn, MPI_Datatype rt,
                  MPI_Comm c) {
  Call call;
  return PMPI_Allgather(s, sn, st, r, rn, rt, c);
}
int MPI_Bcast(void* b, int n, MPI_Datatype t, int root, MPI_Comm c) {
  Call call;
  return PMPI_Bcast(b, n, t, root, c);
}
int MPI_Barrier(MPI_Comm c) {
  Call call;
  return PMPI_Barrier(c);
}
int MPI_Gather(const void* s, int sn, MPI_Datatype st, void* r, int rn, MPI_Datatype rt, int root,
               MPI_Comm c) {
  Call call;
  return PMPI_Gather(s, sn, st, r, rn, rt, root, c);
}
int MPI_Gatherv(const void* s, int sn, MPI_Datatype st, void* r, const int* rn, const int* d,
                MPI_Datatype rt, int root, MPI_Comm c) {
  Call call;
  return PMPI_Gatherv(s, sn, st, r, rn, d, rt, root, c);
}
int MPI_Isend(const void* b, int n, MPI_Datatype t, int dest, int tag, MPI_Comm c,
              MPI_Request* req) {
  Call call;
  return PMPI_Isend(b, n, t, dest, tag, c, req);
}
int MPI_Irecv(void* b, int n, MPI_Datatype t, int src, int tag, MPI_Comm c, MPI_Request* req) {
  Call call;
  return PMPI_Irecv(b, n, t, src, tag, c, req);
}
int MPI_Wait(MPI_Request* req, MPI_Status* st) {
  Call call;
  return PMPI_Wait(req, st);
}
int MPI_Waitall(int n, MPI_Request* req, MPI_Status* st) {
  Call call;
  return PMPI_Waitall(n, req, st);
}
int MPI_Waitany(int n, MPI_Request* req, int* index, MPI_Status* st) {
  Call call;
  return PMPI_Waitany(n, req, index, st);
}
int MPI_Get_count(const MPI_Status* st, MPI_Datatype t, int* count) {
  Call call;
  return PMPI_Get_count(st, t, count);
}
int MPI_Comm_dup(MPI_Comm c, MPI_Comm* out) {
  Call call;
  return PMPI_Comm_dup(c, out);
}
int MPI_Comm_free(MPI_Comm* c) {
  Call call;
  return PMPI_Comm_free(c);
}
int MPI_Comm_split_type(MPI_Comm c, int type, int key, MPI_Info info, MPI_Comm* out) {
  Call call;
  return PMPI_Comm_split_type(c, type, key, info, out);
}
int MPI_Comm_set_errhandler(MPI_Comm c, MPI_Errhandler e) {
  Call call;
  return PMPI_Comm_set_errhandler(c, e);
}
int MPI_Comm_rank(MPI_Comm c, int* r) {
  Call call;
  return PMPI_Comm_rank(c, r);
}
int MPI_Comm_size(MPI_Comm c, int* n) {
  Call call;
  return PMPI_Comm_size(c, n);
}
}

namespace cinesched {
namespace {

using namespace session_scene;

constexpr int kViews = 5;

class AtThisLevel : public testing::TestWithParam<const char*> {};

TEST_P(AtThisLevel, EveryPolicyRendersTheWholeSceneAndKeepsTheLevelsRule) {
  Comm comm(MPI_COMM_WORLD);
  const TriangleMesh whole = whole_scene();
  const TriangleMesh mine = my_part(whole, comm);
  StepInput step = scene_step(mine, kViews, 0, ImageType::static_color);
  const std::vector<Image> reference = reference_images(whole, step);

  std::mutex mutex;
  std::map<int, Image> got;
  Session session(MPI_COMM_WORLD, {.policy = find_policy(GetParam())});
  session.add_sink(callback_sink([&](const ImageEvent& e) {
    std::lock_guard lock(mutex);
    got.insert_or_assign(e.view, e.image);
  }));
  for (int s = 0; s < 2; ++s) {
    step.time = s;
    step.cycle = s;
    step.geometry_changed = s == 0;
    const StepReport report = session.render(step);
    EXPECT_EQ(report.images, kViews);
    EXPECT_EQ(report.tasks_on_calling_thread, session.threads() == 0);
    EXPECT_GE(report.threads, 1);
  }
  if (g_bound) {
    EXPECT_EQ(session.threads(), 0) << "a rank bound to one core got workers";
  }
  for (const auto& [view, image] : got) EXPECT_TRUE(image == reference.at(view)) << view;
  int delivered = 0, mine_count = int(got.size());
  PMPI_Allreduce(&mine_count, &delivered, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(delivered, kViews);

  EXPECT_GT(g_calls.load(), 0) << "the MPI wrappers saw no call: the check checked nothing";
  EXPECT_EQ(g_off_main.load(), 0) << "MPI calls off the thread that initialised MPI";
  EXPECT_EQ(g_concurrent.load(), 0) << "MPI calls at once under a serialising level";
}

INSTANTIATE_TEST_SUITE_P(Session, AtThisLevel,
                         testing::Values("traditional", "render-then-composite", "multi-composite",
                                         "no-gather", "render-composite-overlap", "pipelined"),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (char& c : name) c = c == '-' ? '_' : c;
                           return name;
                         });

}  // namespace
}  // namespace cinesched

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  const std::map<std::string, int> levels{{"single", MPI_THREAD_SINGLE},
                                          {"funneled", MPI_THREAD_FUNNELED},
                                          {"serialized", MPI_THREAD_SERIALIZED},
                                          {"multiple", MPI_THREAD_MULTIPLE}};
  if (argc < 2 || argc > 3 || !levels.contains(argv[1]) ||
      (argc == 3 && std::strcmp(argv[2], "bound") != 0)) {
    std::fprintf(stderr, "usage: %s single|funneled|serialized|multiple [bound] [gtest flags]\n",
                 argv[0]);
    return 2;
  }
  g_bound = argc == 3;
  int provided = 0;
  g_main = std::this_thread::get_id();
  MPI_Init_thread(&argc, &argv, levels.at(argv[1]), &provided);
  g_level = provided;
  int rank = 0;
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank);
  auto& listeners = testing::UnitTest::GetInstance()->listeners();
  if (rank != 0) delete listeners.Release(listeners.default_result_printer());
  const int result = RUN_ALL_TESTS();
  int worst = 0;
  PMPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (rank == 0)
    std::printf("MPI level %s (provided %d): %ld MPI calls checked\n", argv[1], provided,
                g_calls.load());
  MPI_Finalize();
  return worst;
}
