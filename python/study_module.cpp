// cinesched.replay() and cinesched.study(): the study library (study/) for
// a performance engineer's notebook, with results as dicts and lists.
#include "study_module.hpp"

#include <mpi.h>
#include <pybind11/stl.h>

// After Python.h (pybind11): mpi4py's C API.
#include <mpi4py/mpi4py.h>

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "runtime/comm.hpp"
#include "runtime/error.hpp"
#include "runtime/memory_budget.hpp"
#include "study/replay.hpp"
#include "study/study.hpp"
#include "study/study_config.hpp"
#include "study/study_tables.hpp"

namespace cinesched::python {
namespace {

namespace py = pybind11;

// nlohmann's JSON as Python's (dicts, lists, floats, ints, str, None), by
// way of Python's own json module: the one parser of the two sides' rules.
py::object to_python(const nlohmann::ordered_json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

std::optional<std::uint64_t> budget_argument(const py::object& budget) {
  if (budget.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(budget)) return parse_bytes(budget.cast<std::string>());
  if (py::isinstance<py::int_>(budget) && budget.cast<long long>() > 0) {
    return budget.cast<std::uint64_t>();
  }
  throw std::invalid_argument(
      "budget must be a number of bytes > 0, a string such as '64MiB' "
      "or 'unlimited', or None (the recorded one), not " +
      std::string(py::str(py::repr(budget))));
}

py::dict replay_dict(const ReplayResult& r) {
  py::dict d;
  d["input"] = r.setup.input.string();
  d["assumptions"] = to_python(r.assumptions);
  d["check"] = r.check ? to_python(r.check->json()) : py::none();
  py::list predictions;
  for (const auto& p : r.predictions) predictions.append(to_python(p));
  d["predictions"] = predictions;
  return d;
}

StudyConfig config_argument(const Comm& comm, const py::object& config) {
  if (py::isinstance<py::str>(config)) return load_study_config(comm, config.cast<std::string>());
  if (py::isinstance<py::dict>(config)) {
    const std::string text = py::module_::import("json").attr("dumps")(config).cast<std::string>();
    return parse_study_config(nlohmann::json::parse(text), "config");
  }
  throw std::invalid_argument(
      "config must be a built-in name ('quick', 'paper'), a JSON file's path or a dict, not " +
      std::string(py::str(py::repr(config))));
}

// replay() runs on this process alone, a communicator of one whose rank 0
// this process is (runtime/error.hpp): what it throws is that Error, of the
// kind kind_of() says (a bad_input one is raised as cinesched.ArgumentError,
// a ValueError). Python's own exceptions (a TypeError of an argument) pass.
template <class Fn>
decltype(auto) on_this_process(const char* task, Fn&& fn) {
  try {
    return fn();
  } catch (const Error&) {
    throw;
  } catch (const py::error_already_set&) {
    throw;
  } catch (const py::builtin_exception&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(AgreedOnEveryRank{}, 0, task, error_text(e), kind_of(e));
  }
}

// The study's own collectives: an MPI call that failed where no agreement
// can reach ends the job, as the Session does (runtime/error.hpp).
template <class Fn>
void collectively(const Comm& comm, Fn&& fn) {
  try {
    fn();
  } catch (const MpiError& e) {
    std::fprintf(stderr, "cinesched: rank %d: %s; aborting\n", comm.rank(), e.what());
    std::fflush(stderr);
    comm.abort(3);
  }
}

}  // namespace

void add_study_functions(py::module_& m) {
  m.def(
      "replay",
      [](const std::string& input, const std::string& policy, std::optional<int> ranks,
         py::object budget, std::optional<int> threads, std::optional<double> cores_per_rank,
         const std::string& network, const std::string& compositor) {
        return on_this_process("replay", [&] {
          ReplayOptions o{.policy = policy,
                          .ranks = ranks,
                          .budget_bytes = budget_argument(budget),
                          .threads = threads,
                          .cores_per_rank = cores_per_rank,
                          .network = network,
                          .compositor = compositor};
          ReplaySetup setup = replay_setup(input, o);
          ReplayResult result;
          {
            py::gil_scoped_release nogil;  // serial, but long at thousands of ranks
            result = replay(setup);
          }
          return replay_dict(result);
        });
      },
      py::arg("input"), py::kw_only(), py::arg("policy") = "all", py::arg("ranks") = py::none(),
      py::arg("budget") = py::none(), py::arg("threads") = py::none(),
      py::arg("cores_per_rank") = py::none(), py::arg("network") = "", py::arg("compositor") = "",
      "Predicts policies from a recorded run (a `render --trace` file, a run.json or a "
      "synth-trace file), as `cinesched replay --json` does, on this process alone.\n"
      "Returns {'input', 'assumptions', 'check', 'predictions'}: the assumptions every "
      "prediction rests on (compositor, network and its rates, ranks, threads, cores per rank, "
      "budget), the recorded policy's replay beside the recorded time (None for a synth-trace "
      "file), and one dict per policy (docs/schema/replay.schema.json). Options left None or "
      "'' are the recorded run's. Raises cinesched.Error (rank 0: this process): for bad input "
      "a cinesched.ArgumentError, also a ValueError, naming the field.");

  m.def(
      "study",
      [](py::object comm, py::object config, const std::string& out, bool resume,
         const std::string& reuse_costs) {
        // mpi4py's C API is bound per translation unit.
        if (import_mpi4py() < 0) throw py::error_already_set();
        MPI_Comm* host = PyMPIComm_Get(comm.ptr());  // a TypeError unless an mpi4py Comm
        if (host == nullptr) throw py::error_already_set();
        if (*host == MPI_COMM_NULL) throw py::value_error("comm is MPI.COMM_NULL");
        const Comm c = Comm(*host).duplicate();
        const StudyOptions options{.out = std::filesystem::absolute(out).lexically_normal(),
                                   .resume = resume,
                                   .reuse_costs = reuse_costs};
        StudyConfig cfg;
        std::vector<StudyRow> rows;
        std::string summary;
        StudyTables tables;
        // Each step agreed on every rank, so that only a cinesched.Error
        // leaves: the config is read on rank 0 and broadcast, and checked
        // alike everywhere; claim_study_out and run_study throw on every
        // rank together; the tables are rank 0's alone.
        collectively(c, [&] {
          all_or_none(c, "checking the config", [&] {
            cfg = config_argument(c, config);
            if (std::string why = study_config_problem(cfg, c.size()); !why.empty()) {
              throw StudyConfigError("config: " + why);
            }
          });
          // Meshes and plans, before anything is written, as `cinesched study` checks them.
          all_or_none(c, "checking the config", [&] {
            if (std::string why = study_input_problem(c, cfg); !why.empty())
              throw StudyConfigError("config: " + why);
          });
          py::gil_scoped_release nogil;  // collective, minutes long
          std::unique_ptr<OutputLock> lock;
          all_or_none(c, "claiming the output directory",
                      [&] { lock = claim_study_out(c, cfg, options); });
          all_or_none(c, "running the study", [&] { rows = run_study(c, cfg, options, {}); });
          all_or_none(c, "writing the tables", [&] {
            if (c.rank() != 0) return;
            tables = study_tables(rows, cfg);
            summary = write_study_tables(options.out, tables);
          });
        });
        py::list row_list;
        for (const StudyRow& r : rows) row_list.append(to_python(study_row_json(r)));
        py::dict d;
        d["out"] = options.out.string();
        d["rows"] = row_list;
        d["summary"] = summary;
        d["spearman"] = tables.spearman;
        d["spearman_cells"] = tables.spearman_cells;
        return d;
      },
      py::arg("comm"), py::arg("config"), py::arg("out"), py::kw_only(), py::arg("resume") = false,
      py::arg("reuse_costs") = "",
      "Runs a study (collective on the mpi4py communicator `comm`), as `cinesched study` does "
      "without its plots: cells at comm's size measured, the others simulated on synth-trace "
      "costs. `config` is 'quick', 'paper', a JSON file's path or a dict of the same keys "
      "(docs/STUDY.md). Writes results.csv/json and tables/ in `out`. Returns {'out', 'rows', "
      "'summary', 'spearman', 'spearman_cells'}: the rows (results.json's, "
      "docs/schema/results.schema.json) and the tables' text on rank 0, [] and '' elsewhere. "
      "Raises cinesched.Error on every rank alike: for a bad config or out a "
      "cinesched.ArgumentError (also a ValueError), naming the field.");
}

}  // namespace cinesched::python
