// GoogleTest main for tests that run under mpiexec: every rank runs every
// test, only rank 0 prints, and a test fails if it failed on any rank.
#include <gtest/gtest.h>
#include <mpi.h>
#include <tbb/global_control.h>

namespace {

// Folds each test's result over all ranks so rank 0 reports a failure that
// happened elsewhere; the collective also keeps ranks in step between tests.
class AllRanksListener : public testing::EmptyTestEventListener {
  void OnTestEnd(const testing::TestInfo& info) override {
    int failed = info.result()->Failed() ? 1 : 0;
    int any = 0;
    MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (any && !failed && rank == 0) {
      ADD_FAILURE() << "test failed on another rank";
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  testing::InitGoogleTest(&argc, argv);
  // This host lets oneTBB run as many workers as the tests ask for; the
  // library never raises the limit itself (runtime/executor.hpp).
  tbb::global_control workers(tbb::global_control::max_allowed_parallelism, 64);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  auto& listeners = testing::UnitTest::GetInstance()->listeners();
  if (rank != 0) delete listeners.Release(listeners.default_result_printer());
  listeners.Append(new AllRanksListener);
  int result = RUN_ALL_TESTS();
  int worst = 0;
  MPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return worst;
}
