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
#include <optional>
#include <string>
#include <thread>
#include <vector>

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

// What stopped the parse, said by the rank that stopped first: --help's
// text (`stop_code` 0), or the error with that rank named when it is not 0.
void say_why_stopped(CLI::App& app, const std::exception_ptr& stop, int stop_code, int rank) {
  try {
    std::rethrow_exception(stop);
  } catch (const CLI::ParseError& e) {
    if (stop_code == 0) {
      app.exit(e);
    } else {
      const std::string who = rank == 0 ? std::string() : fmt::format("rank {}: ", rank);
      std::fprintf(stderr, "cinesched: %s%s\nRun with --help for the allowed values.\n",
                   who.c_str(), e.what());
    }
  }
}

// MPI_THREAD_MULTIPLE: see runtime/executor.hpp for why. Returns the level
// the MPI library provides.
int start_mpi(int& argc, char**& argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  return provided;
}

// Keep freed image memory in the heap for the next image instead of
// returning it to the kernel: touching fresh pages costs ~10 us per 4 KiB
// on virtual machines, more than compositing them. What the heap keeps
// never exceeds the run's peak of live images, which the budget bounds.
// The CLI owns its process, so it may set this; the library never does
// (a host's heap is the host's: the Session recycles its images instead).
void keep_image_memory_in_heap() {
  // glibc's maximum: image planes up to 32 MiB (explorable payload up to
  // about 1670^2 pixels) come from the heap; larger ones are still mapped.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
  // One arena: glibc unmaps a worker thread arena's 64 MiB heaps once they
  // empty, whatever the trim threshold, so images made on workers would
  // fault in afresh every time.
  mallopt(M_ARENA_MAX, 1);
}

// Every log line says its rank; rank 0 warns of a thread level below what
// the executor asks for.
void set_up_logging(const cinesched::Comm& world, int provided) {
  spdlog::set_pattern(fmt::format("[%H:%M:%S.%e] [rank {}] [%l] %v", world.rank()));
  if (provided < MPI_THREAD_MULTIPLE && world.rank() == 0) {
    spdlog::warn("the MPI library provides thread level {} < MPI_THREAD_MULTIPLE", provided);
  }
}

// A subcommand's name and what runs it once parsed.
struct Subcommand {
  std::string name;
  cinesched::CommandRunner run;
};

// The program's own flags into `log_level`, and its subcommands.
std::vector<Subcommand> add_commands(CLI::App& app, std::string& log_level) {
  app.require_subcommand(1);
  app.add_option("--log-level", log_level, "trace | debug | info | warn | error | off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  return {{"render", cinesched::add_render_command(app)},
          {"plan", cinesched::add_plan_command(app)},
          {"replay", cinesched::add_replay_command(app)},
          {"synth-trace", cinesched::add_synth_trace_command(app)},
          {"study", cinesched::add_study_command(app)},
          {"recolour", cinesched::add_recolour_command(app)}};
}

// Parses the arguments on every rank (collective). Returns the exit code if
// the program stops here (--help: 0; a usage error: 2, said once), or
// nothing to go on. Every rank parses the same arguments, but a check that
// looks at the file system (an existing file, a directory) may see it
// otherwise on a rank that started late: the ranks agree on the lowest one
// that stopped, and that one speaks, so that none goes on alone into a
// collective.
std::optional<int> agreed_parse(CLI::App& app, int argc, char** argv,
                                const cinesched::Comm& world) {
  std::exception_ptr stop;  // kept whole: app.exit tells --help from errors by its type
  int stop_code = 0;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    stop = std::current_exception();
    stop_code = e.get_exit_code();
  }
  int first_stopped = stop ? world.rank() : INT_MAX;
  MPI_Allreduce(MPI_IN_PLACE, &first_stopped, 1, MPI_INT, MPI_MIN, world.handle());
  if (first_stopped == INT_MAX) return std::nullopt;
  MPI_Bcast(&stop_code, 1, MPI_INT, first_stopped, world.handle());
  if (world.rank() == first_stopped) say_why_stopped(app, stop, stop_code, first_stopped);
  return stop_code == 0 ? 0 : cinesched::kUsageError;
}

// Runs the subcommand the arguments named; returns its exit code. A command
// lets nothing out on purpose; if something does, every rank ends with the
// failed-run code, not std::terminate's 134.
int run_subcommand(const CLI::App& app, const std::vector<Subcommand>& commands,
                   const cinesched::Comm& world) {
  int code = 0;
  try {
    for (const Subcommand& c : commands) {
      if (app.got_subcommand(c.name)) code = c.run(world);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cinesched: rank %d: %s\n", world.rank(), e.what());
    world.abort(cinesched::kRunFailed);
  }
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  const int provided = start_mpi(argc, argv);
  keep_image_memory_in_heap();
  cinesched::Comm world(MPI_COMM_WORLD);
  set_up_logging(world, provided);

  CLI::App app{"cinesched: schedules multi-image sort-last parallel rendering", "cinesched"};
  std::string log_level = "info";
  const std::vector<Subcommand> commands = add_commands(app, log_level);

  delay_for_tests(world.rank());
  if (const std::optional<int> stopped = agreed_parse(app, argc, argv, world)) {
    MPI_Finalize();
    return *stopped;
  }
  spdlog::set_level(spdlog::level::from_str(log_level));
  const int code = run_subcommand(app, commands, world);
  MPI_Finalize();
  return code;
}
