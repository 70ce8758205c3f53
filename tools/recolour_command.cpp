#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "tasks/database_directory.hpp"
#include "tasks/recolour_database.hpp"
#include "tools/commands.hpp"
#include "tools/job_options.hpp"

namespace cinesched {
namespace {

// The flags as typed.
struct RecolourFlags {
  std::string db, out, colour_map = "viridis", scalar_range = "auto";
  bool flat = false;
};

void add_recolour_flags(CLI::App& cmd, RecolourFlags& flags) {
  cmd.add_option("DB", flags.db, "the explorable Cinema database")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd.add_option("--out", flags.out, "the new database's directory")->required();
  cmd.add_option("--colour-map", flags.colour_map, colour_map_names())
      ->capture_default_str()
      ->check(from_parser("MAP", [](const std::string& v) { parse_colour_map(v); }));
  cmd.add_option("--scalar-range", flags.scalar_range,
                 "LO,HI: the scalar values at the colour map's ends; auto: the least and "
                 "greatest scalar of all the database's images")
      ->capture_default_str()
      ->check(from_parser("auto|LO,HI", [](const std::string& v) { parse_scalar_range(v); }));
  cmd.add_flag("--flat", flags.flat, "the base colour, shaded, instead of the scalar's");
}

}  // namespace

CommandRunner add_recolour_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "recolour",
      "write a static, browsable copy of an explorable database (--type explorable), its "
      "images coloured by the scalar");
  auto flags = std::make_shared<RecolourFlags>();
  add_recolour_flags(*cmd, *flags);
  return [flags](const Comm& comm) {
    // File work on one process: the other ranks of an mpiexec wait for its answer.
    int code = 0;
    if (comm.rank() == 0) {
      try {
        const RecolourReport r =
            recolour_database(flags->db, flags->out,
                              {.flat = flags->flat,
                               .map = parse_colour_map(flags->colour_map),
                               .range = parse_scalar_range(flags->scalar_range)});
        std::cout << "Cinema database: " << flags->out << "  (" << r.images
                  << " images recoloured, scalar range " << r.range[0] << " to " << r.range[1]
                  << ")\n";
      } catch (const std::invalid_argument& e) {
        std::cerr << "cinesched recolour: " << e.what() << '\n';
        code = kUsageError;
      } catch (const OutputBusy& e) {
        std::cerr << "cinesched recolour: --out: " << e.what() << '\n';
        code = kUsageError;
      } catch (const std::exception& e) {
        std::cerr << "cinesched recolour: " << e.what() << '\n';
        code = kRunFailed;
      }
    }
    check_mpi(MPI_Bcast(&code, 1, MPI_INT, 0, comm.handle()), "MPI_Bcast");
    return code;
  };
}

}  // namespace cinesched
