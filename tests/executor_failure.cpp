// A collective task "boom" that throws on rank 2 while the other ranks are
// inside the same collective: nothing but an abort reaches them, so the job
// must end, not hang (local failures are values: tests/executor_test.cpp).
#include <mpi.h>

#include <chrono>
#include <stdexcept>
#include <thread>

#include "runtime/executor.hpp"

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  cinesched::Comm comm(MPI_COMM_WORLD);
  cinesched::Plan plan(comm.size());
  const int victim = comm.size() > 2 ? 2 : comm.size() - 1;
  plan.add_task({.kind = "work", .name = "boom"});
  cinesched::TaskBodies bodies;
  bodies["work"] = [victim](cinesched::TaskContext& ctx) {
    if (ctx.rank() != victim) {
      ctx.comm().barrier();  // waits for the victim forever
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    throw std::runtime_error("deliberate failure for the test");
  };
  cinesched::Executor exec(comm, {.threads = 1});
  exec.run(plan, bodies);
  MPI_Finalize();
  return 0;  // never reached when the failure propagates
}
