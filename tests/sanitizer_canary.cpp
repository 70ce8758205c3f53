// A deliberate bug of ours, run through the Executor under MPI, that the
// sanitizer build must report: the suppressions in tools/sanitizers/ may
// name libraries, never the paths our own code runs on. Built only with
// -DCINESCHED_SANITIZE; the tests expect the report, not a clean exit.
//   sanitizer_canary leak   a task on a oneTBB worker leaks objects (LSan)
//   sanitizer_canary race   a local task on a worker and a collective on the
//                           communication thread write one int unguarded (TSan)
#include <mpi.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "runtime/executor.hpp"

namespace {

void* volatile g_sink = nullptr;
int g_shared = 0;  // written by two tasks without a lock: the race
std::atomic<int> g_arrived{0};

// Never inlined, so that the stack of every report names it.
[[gnu::noinline]] void canary_leak() {
  for (int i = 0; i < 16; ++i) {
    g_sink = new std::string(100, 'x');
    g_sink = nullptr;  // the last pointer to it is gone
  }
}

// Overwrites the stack below, so no stale copy of a pointer keeps an object alive.
[[gnu::noinline]] void scrub_stack() {
  volatile char scratch[4096];
  for (volatile char& c : scratch) c = 0;
}

// Both tasks wait, with relaxed atomics (no happens-before for TSan), until
// the other has started, so both are inside their bodies at once.
[[gnu::noinline]] void canary_race(int value) {
  g_arrived.fetch_add(1, std::memory_order_relaxed);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (g_arrived.load(std::memory_order_relaxed) < 2 && std::chrono::steady_clock::now() < until)
    std::this_thread::yield();
  g_shared = value;
}

}  // namespace

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  const std::string mode = argc > 1 ? argv[1] : "";
  cinesched::Comm comm(MPI_COMM_WORLD);
  cinesched::Plan plan(comm.size());
  cinesched::TaskBodies bodies;
  if (mode == "leak") {
    for (int r = 0; r < comm.size(); ++r) plan.add_task({.kind = "leak", .name = "L", .rank = r});
    bodies["leak"] = [](cinesched::TaskContext&) {
      canary_leak();
      scrub_stack();
    };
  } else if (mode == "race") {
    // No edge between the two: the executor may run them at the same time.
    for (int r = 0; r < comm.size(); ++r) plan.add_task({.kind = "local", .name = "W", .rank = r});
    plan.add_task({.kind = "collective", .name = "C"});
    bodies["local"] = [](cinesched::TaskContext&) { canary_race(1); };
    bodies["collective"] = [](cinesched::TaskContext&) { canary_race(2); };
  } else {
    std::fprintf(stderr, "usage: sanitizer_canary leak|race\n");
    MPI_Finalize();
    return 2;
  }
  {
    cinesched::Executor exec(comm, {.threads = 1});
    exec.run(plan, bodies);
  }
  std::printf("canary %s ran (shared %d)\n", mode.c_str(), g_shared);
  MPI_Finalize();
  return 0;
}
