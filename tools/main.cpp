// cinesched: multi-image sort-last rendering from the command line.
#include <mpi.h>
#include <spdlog/spdlog.h>
#include <tbb/global_control.h>

#include <malloc.h>
#include <CLI/CLI.hpp>
#include <climits>
#include <cstdlib>

#include "tools/commands.hpp"

int main(int argc, char** argv) {
  // MPI_THREAD_MULTIPLE: see runtime/executor.hpp for why.
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  // Keep freed image memory in the heap for the next image instead of
  // returning it to the kernel: touching fresh pages costs ~10 us per 4 KiB
  // on virtual machines like this one, more than compositing them. What the
  // heap keeps never exceeds the run's peak of live images, which the budget
  // bounds. An in situ application embedding the library would do the same.
  // glibc's maximum: image planes up to 32 MiB (explorable payload up to
  // about 1670^2 pixels) come from the heap; larger ones are still mapped.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
  // One arena: glibc unmaps a worker thread arena's 64 MiB heaps once they
  // empty, whatever the trim threshold, so images made on workers would
  // fault in afresh every time.
  mallopt(M_ARENA_MAX, 1);
  // mpiexec may bind a rank to one core, and oneTBB would then give the
  // executor no worker at all; the user's --threads is the authority here.
  // The library never raises this limit itself: this program is its host.
  tbb::global_control workers(tbb::global_control::max_allowed_parallelism, 256);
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

  int code = 0;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Every rank parsed the same arguments, so every rank stops here alike;
    // only rank 0 speaks.
    if (world.rank() == 0) {
      if (e.get_exit_code() == 0) {
        app.exit(e);
      } else {
        std::fprintf(stderr, "cinesched: %s\nRun with --help for the allowed values.\n", e.what());
      }
    }
    MPI_Finalize();
    return e.get_exit_code() == 0 ? 0 : cinesched::kUsageError;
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
