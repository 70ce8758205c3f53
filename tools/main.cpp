// cinesched: multi-image sort-last rendering from the command line.
#include <mpi.h>
#include <spdlog/spdlog.h>

#include <malloc.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>
#include <thread>

#include "tools/commands.hpp"

namespace {

// CINESCHED_TEST_DELAY=RANK:SECONDS[:MARKER] holds that rank back before it
// parses its arguments: tests/delayed_rank_test.sh changes the file system
// meanwhile, as a rank that starts late would find it changed. The held
// rank first creates MARKER, so the test changes the files only once every
// rank is past MPI_Init, whatever the machine's load.
void delay_for_tests(int rank) {
  const char* spec = std::getenv("CINESCHED_TEST_DELAY");
  int who = -1;
  double seconds = 0;
  char marker[4096] = {};
  if (!spec || std::sscanf(spec, "%d:%lf:%4095s", &who, &seconds, marker) < 2 || who != rank)
    return;
  if (marker[0] != '\0') std::ofstream(marker) << "held\n";
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

}  // namespace

int main(int argc, char** argv) {
  // MPI_THREAD_MULTIPLE: see runtime/executor.hpp for why.
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  // Keep freed image memory in the heap for the next image instead of
  // returning it to the kernel: touching fresh pages costs ~10 us per 4 KiB
  // on virtual machines, more than compositing them. What the heap keeps
  // never exceeds the run's peak of live images, which the budget bounds.
  // The CLI owns its process, so it may set this; the library never does
  // (a host's heap is the host's: the Session recycles its images instead).
  // glibc's maximum: image planes up to 32 MiB (explorable payload up to
  // about 1670^2 pixels) come from the heap; larger ones are still mapped.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
  // One arena: glibc unmaps a worker thread arena's 64 MiB heaps once they
  // empty, whatever the trim threshold, so images made on workers would
  // fault in afresh every time.
  mallopt(M_ARENA_MAX, 1);
  cinesched::Comm world(MPI_COMM_WORLD);
  spdlog::set_pattern(fmt::format("[%H:%M:%S.%e] [rank {}] [%l] %v", world.rank()));
  if (provided < MPI_THREAD_MULTIPLE && world.rank() == 0) {
    spdlog::warn("the MPI library provides thread level {} < MPI_THREAD_MULTIPLE", provided);
  }

  CLI::App app{"cinesched: schedules multi-image sort-last parallel rendering", "cinesched"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace | debug | info | warn | error | off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  auto render = cinesched::add_render_command(app);
  auto plan = cinesched::add_plan_command(app);
  auto replay = cinesched::add_replay_command(app);
  auto synth_trace = cinesched::add_synth_trace_command(app);
  auto study = cinesched::add_study_command(app);
  auto recolour = cinesched::add_recolour_command(app);

  delay_for_tests(world.rank());
  int code = 0;
  // Every rank parses the same arguments, but a check that looks at the file
  // system (an existing file, a directory) may see it otherwise on a rank
  // that started late: the ranks agree on the lowest one that stopped, and
  // that one speaks, so that none goes on alone into a collective.
  std::exception_ptr stop;  // kept whole: app.exit tells --help from errors by its type
  int stop_code = 0;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    stop = std::current_exception();
    stop_code = e.get_exit_code();
  }
  int first_stopped = stop ? world.rank() : INT_MAX;
  MPI_Allreduce(MPI_IN_PLACE, &first_stopped, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (first_stopped != INT_MAX) {
    MPI_Bcast(&stop_code, 1, MPI_INT, first_stopped, MPI_COMM_WORLD);
    if (world.rank() == first_stopped) {
      try {
        std::rethrow_exception(stop);
      } catch (const CLI::ParseError& e) {
        if (stop_code == 0) {
          app.exit(e);
        } else {
          const std::string who =
              first_stopped == 0 ? std::string() : fmt::format("rank {}: ", first_stopped);
          std::fprintf(stderr, "cinesched: %s%s\nRun with --help for the allowed values.\n",
                       who.c_str(), e.what());
        }
      }
    }
    MPI_Finalize();
    return stop_code == 0 ? 0 : cinesched::kUsageError;
  }
  spdlog::set_level(spdlog::level::from_str(log_level));
  try {
    if (app.got_subcommand("render")) code = render(world);
    if (app.got_subcommand("plan")) code = plan(world);
    if (app.got_subcommand("replay")) code = replay(world);
    if (app.got_subcommand("synth-trace")) code = synth_trace(world);
    if (app.got_subcommand("study")) code = study(world);
    if (app.got_subcommand("recolour")) code = recolour(world);
  } catch (const std::exception& e) {
    // A command lets nothing out on purpose; if something does, end every
    // rank with the failed-run code, not std::terminate's 134.
    std::fprintf(stderr, "cinesched: rank %d: %s\n", world.rank(), e.what());
    world.abort(cinesched::kRunFailed);
  }
  MPI_Finalize();
  return code;
}
