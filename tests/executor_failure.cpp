// A plan whose task "boom" throws on rank 2 while the other ranks are
// already waiting in a collective: the job must end, not hang.
#include <mpi.h>
#include <spdlog/spdlog.h>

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
  plan.add_task({.kind = "work", .name = "boom", .rank = victim});
  plan.add_task({.kind = "barrier", .name = "after-boom", .after = {0}});
  cinesched::TaskBodies bodies;
  bodies["work"] = [](cinesched::TaskContext&) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    throw std::runtime_error("deliberate failure for the test");
  };
  bodies["barrier"] = [](cinesched::TaskContext& ctx) { ctx.comm().barrier(); };
  cinesched::Executor exec(comm, {.threads = 1});
  exec.run(plan, bodies);
  MPI_Finalize();
  return 0;  // never reached when the failure propagates
}
