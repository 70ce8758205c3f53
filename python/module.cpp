// The `cinesched` Python module: the Session (session/session.hpp) for
// workflow engines and Python simulations, on an mpi4py communicator, with
// numpy arrays in and images out as numpy arrays (docs/API.md, "Python").
//
// The GIL: render() releases it, because the Session's worker threads call
// the Python callbacks, which take it back for the call; a callback holding
// the GIL while render() waited for it would deadlock the step.
//
// Collectives: a Python argument that is wrong on one rank must not leave
// the others waiting inside render(). The arguments are checked on every
// rank and agreed on (all_or_none) before the Session sees them, so a bad
// one is the same cinesched.ArgumentError on every rank.
#include <mpi.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <spdlog/logger.h>
#include <spdlog/sinks/stdout_sinks.h>

#include <cinesched/cinesched.hpp>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "numpy_io.hpp"
#include "study_module.hpp"
// After Python.h (pybind11): mpi4py's C API.
#include <mpi4py/mpi4py.h>

namespace cinesched::python {
namespace {

// cinesched.Error and its subclass cinesched.ArgumentError, made at import.
PyObject* error_type = nullptr;
PyObject* argument_error_type = nullptr;

// Sets the Python error for `e`: an instance of `type` with kind, rank, task
// and message, caused by `cause` when there is one.
void set_python_error(const Error& e, PyObject* type, py::handle cause = {}) {
  py::object exc = py::reinterpret_borrow<py::object>(type)(e.what());
  exc.attr("kind") = std::string(to_string(e.kind()));
  exc.attr("rank") = e.rank();
  exc.attr("task") = e.task();
  exc.attr("message") = e.message();
  if (cause) PyException_SetCause(exc.ptr(), cause.inc_ref().ptr());
  PyErr_SetObject(type, exc.ptr());
}

// cinesched.ArgumentError (also a ValueError) for bad input, else cinesched.Error.
PyObject* type_of(const Error& e) {
  return e.kind() == ErrorKind::bad_input ? argument_error_type : error_type;
}

[[noreturn]] void raise_error(const Error& e, py::handle cause = {}) {
  set_python_error(e, type_of(e), cause);
  throw py::error_already_set();
}

// `obj` as T, or std::invalid_argument naming the argument and what it takes.
template <class T>
T argument(py::handle obj, const char* name, const char* wanted) {
  try {
    return py::cast<T>(obj);
  } catch (const py::cast_error&) {
    throw std::invalid_argument(std::string(name) + " must be " + wanted + ", not " +
                                std::string(py::str(py::repr(obj))));
  }
}

Vec3 vec3(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }
py::tuple tuple3(const Vec3& v) { return py::make_tuple(v.x, v.y, v.z); }

Box box_argument(py::handle obj, const char* name) {
  const auto b =
      argument<std::array<std::array<float, 3>, 2>>(obj, name, "((x0, y0, z0), (x1, y1, z1))");
  return {vec3(b[0]), vec3(b[1])};
}

ImageType image_type_argument(py::handle obj) {
  const auto text = argument<std::string>(obj, "type", "'static' or 'explorable'");
  for (ImageType t : {ImageType::static_color, ImageType::explorable})
    if (text == to_string(t)) return t;
  throw std::invalid_argument("type must be 'static' or 'explorable', not '" + text + "'");
}

Vec3 normalised(Vec3 v, const char* name) {
  const float len = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  if (!(len > 0) || !std::isfinite(len))
    throw std::invalid_argument(std::string(name) + " must be a finite non-zero vector");
  return {v.x / len, v.y / len, v.z / len};
}

// A camera from a host's possibly unnormalised direction and up: the
// renderer wants both unit and orthogonal.
View make_view(const std::array<float, 3>& position, const std::array<float, 3>& direction,
               const std::array<float, 3>& up, float fov_y_degrees, float phi, float theta) {
  const Vec3 d = normalised(vec3(direction), "direction");
  Vec3 u = vec3(up);
  const float along = u.x * d.x + u.y * d.y + u.z * d.z;
  u = {u.x - along * d.x, u.y - along * d.y, u.z - along * d.z};
  if (!(fov_y_degrees > 0 && fov_y_degrees < 180))
    throw std::invalid_argument("fov_y_degrees must be in (0, 180)");
  return {
      Camera{vec3(position), d, normalised(u, "up (less its part along direction)"), fov_y_degrees},
      phi, theta};
}

Logger stderr_logger(int rank) {
  // stderr_sink, not the colour sink: logs often end up in files.
  auto logger = std::make_shared<spdlog::logger>("cinesched",
                                                 std::make_shared<spdlog::sinks::stderr_sink_mt>());
  logger->set_pattern("[%H:%M:%S.%e] [rank " + std::to_string(rank) + "] [%l] %v");
  logger->set_level(spdlog::level::info);
  return logger;
}

py::dict report_dict(const StepReport& r) {
  py::dict d;
  d["index"] = r.index;
  d["images"] = r.images;
  d["views_requested"] = r.views_requested;
  d["predicted_seconds"] = r.predicted_seconds;
  d["batch_size"] = r.batch_size;
  d["seconds"] = r.seconds;
  d["run_seconds"] = r.run_seconds;
  d["render_seconds"] = r.render_seconds;
  d["composite_seconds"] = r.composite_seconds;
  d["composite_wait_seconds"] = r.composite_wait_seconds;
  d["composite_transport_used"] = r.composite_transport_used;
  d["composites_in_place"] = r.composites_in_place;
  d["composites_as_messages"] = r.composites_as_messages;
  d["gathers_in_place"] = r.gathers_in_place;
  d["gathers_as_messages"] = r.gathers_as_messages;
  d["write_seconds"] = r.write_seconds;
  d["bvh_seconds"] = r.bvh_seconds;
  d["plan_reused"] = r.plan_reused;
  d["cost_network"] = r.cost_network;
  d["peak_reserved_bytes"] = r.peak_reserved_bytes;
  d["threads"] = r.threads;
  d["tasks_on_calling_thread"] = r.tasks_on_calling_thread;
  d["ranks_on_node"] = r.ranks_on_node;
  return d;
}

// What the callbacks of one Session hand back to its render(): the first
// Python exception a callback raised in this step on this rank, which the
// cinesched.Error then carries as __cause__ (with its traceback). Touched
// with the GIL held only.
struct CallbackFailures {
  py::object first;
};

// Calls Python from a thread of the Session without the GIL: takes it, and
// turns a Python exception into a C++ one thrown without it (the Session
// makes that the step's Error), keeping the first for __cause__.
template <class Call>
void call_python(CallbackFailures& failures, const Call& call) {
  std::string failure;
  {
    py::gil_scoped_acquire gil;
    try {
      call();
      return;
    } catch (py::error_already_set& e) {
      if (!failures.first) {
        // pybind11 keeps the traceback apart; put it back for __cause__.
        if (e.trace()) PyException_SetTraceback(e.value().ptr(), e.trace().ptr());
        failures.first = e.value();
      }
      failure =
          std::string(py::str(e.type().attr("__name__"))) + ": " + std::string(py::str(e.value()));
    }
  }
  throw std::runtime_error(failure);
}

class PySession {
 public:
  PySession(py::object comm, const std::string& policy, int threads, py::object budget_bytes,
            const std::string& compositor, bool log)
      : failures_(std::make_shared<CallbackFailures>()) {
    MPI_Comm* host = PyMPIComm_Get(comm.ptr());  // a TypeError unless an mpi4py Comm
    if (host == nullptr) throw py::error_already_set();
    if (*host == MPI_COMM_NULL) throw py::value_error("comm is MPI.COMM_NULL");
    // Checked on every rank and agreed on before the Session's collectives:
    // a rank that raised here alone would leave the others waiting in them.
    SessionOptions options{.threads = threads};
    std::string problem;
    try {
      options.policy = find_policy(policy);
      if (!budget_bytes.is_none())
        options.budget_bytes = argument<std::uint64_t>(budget_bytes, "budget_bytes",
                                                       "a number of bytes or None (unlimited)");
      options.compositor.algorithm = parse_compositor(compositor);
    } catch (const std::exception& e) {
      problem = e.what();
    }
    std::optional<Error> refused;
    {
      py::gil_scoped_release nogil;  // collective: other Python threads may run meanwhile
      comm_ = std::make_unique<Comm>(Comm(*host).duplicate());
      try {
        all_or_none(*comm_, "checking the Session's arguments", [&] {
          if (!problem.empty()) throw std::invalid_argument(problem);
        });
      } catch (const Error& e) {
        refused = e;
      }
      if (!refused) {
        if (log) options.log = stderr_logger(comm_->rank());
        try {
          session_ = std::make_unique<Session>(*host, std::move(options));
        } catch (const Error& e) {
          refused = e;
        }
      }
    }
    if (refused) raise_error(*refused);
  }

  // The Session owns the sinks, and with them the Python callables: it is
  // destroyed here or in close(), both with the GIL held.
  ~PySession() = default;

  void add_cinema_sink(const std::string& path, py::object restart_cycle) {
    CinemaSinkOptions options;
    if (!restart_cycle.is_none())
      options.restart_cycle =
          argument<std::int64_t>(restart_cycle, "restart_cycle", "an integer or None");
    session().add_sink(std::make_shared<CinemaSink>(path, std::move(options)));
  }

  void add_callback(py::function fn, py::object on_outcome) {
    std::function<void(const StepInfo&, bool)> outcome;
    if (!on_outcome.is_none()) {
      outcome = [on_outcome = py::function(on_outcome), failures = failures_](const StepInfo& step,
                                                                              bool succeeded) {
        call_python(*failures, [&] { on_outcome(step.index, succeeded); });
      };
    }
    session().add_sink(callback_sink(
        [fn = std::move(fn), failures = failures_](const ImageEvent& event) {
          call_python(*failures, [&] { fn(image_event(event)); });
        },
        std::move(outcome)));
  }

  py::dict render(py::object time, py::object cycle, py::object positions, py::object indices,
                  py::object scalars, py::object bounds, py::object views, py::object camera,
                  py::object count, py::object width, py::object height, py::object type,
                  py::object colouring, py::object geometry_changed,
                  py::object time_budget_seconds) {
    Session& s = session();
    StepInput step;
    std::string problem;
    try {
      step.time = argument<double>(time, "time", "a number");
      step.cycle = argument<std::int64_t>(cycle, "cycle", "an integer");
      step.geometry_changed = argument<bool>(geometry_changed, "geometry_changed", "a bool");
      step.time_budget_seconds =
          argument<double>(time_budget_seconds, "time_budget_seconds", "a number");
      step.bounds = box_argument(bounds, "bounds");
      step.width = argument<int>(width, "width", "an integer");
      step.height = argument<int>(height, "height", "an integer");
      step.type = image_type_argument(type);
      if (!colouring.is_none()) {
        const auto range =
            argument<std::array<float, 2>>(colouring, "colouring", "(lo, hi) or None");
        step.colouring = {.enabled = true, .lo = range[0], .hi = range[1]};
      }
      if (!views.is_none()) {
        for (py::handle v : argument<py::sequence>(views, "views", "a list of cinesched.View"))
          step.views.push_back(argument<View>(v, "views", "a list of cinesched.View"));
      } else {
        if (count.is_none()) throw std::invalid_argument("pass views=[...] or count=N");
        const auto kind = parse_camera_set(
            argument<std::string>(camera, "camera", "'cinema', 'inverse-cinema' or 'surface'"));
        step.views = make_views(kind, argument<int>(count, "count", "an integer"), step.bounds);
      }
      if (step.geometry_changed || !positions.is_none() || !indices.is_none()) {
        step.mesh.positions = rows_of<float>(positions, "positions", 3);
        step.mesh.indices = rows_of<std::uint32_t>(indices, "indices", 3);
        if (!scalars.is_none()) {
          step.mesh.scalars = rows_of<float>(scalars, "scalars", 0);
          if (step.mesh.scalars.size() * 3 != step.mesh.positions.size()) {
            throw std::invalid_argument("scalars has " + std::to_string(step.mesh.scalars.size()) +
                                        " values for " +
                                        std::to_string(step.mesh.positions.size() / 3) +
                                        " vertices: it needs one per vertex");
          }
        }
      }
    } catch (const std::exception& e) {
      problem = e.what();
    }

    failures_->first = py::object();
    std::optional<Error> failed;
    StepReport report;
    {
      // The arrays stay referenced by the caller's frame for the whole call.
      py::gil_scoped_release nogil;
      try {
        all_or_none(*comm_, "checking the arguments", [&] {
          if (!problem.empty()) throw std::invalid_argument(problem);
        });
      } catch (const Error& e) {
        failed = e;
      }
      if (!failed) {
        try {
          report = s.render(step);
        } catch (const Error& e) {
          failed = e;
        }
      }
    }
    if (failed) {
      py::object cause = std::move(failures_->first);
      if (failed->rank() != comm_->rank()) cause = py::object();
      raise_error(*failed, cause);
    }
    return report_dict(report);
  }

  /// Ends the Session (collective); later calls raise.
  void close() { session_.reset(); }

  int threads() { return session().threads(); }

 private:
  Session& session() {
    if (!session_) throw std::logic_error("the cinesched.Session is closed");
    return *session_;
  }

  std::shared_ptr<CallbackFailures> failures_;
  std::unique_ptr<Comm> comm_;  // the binding's own, for agreeing on arguments
  std::unique_ptr<Session> session_;
};

}  // namespace
}  // namespace cinesched::python

PYBIND11_MODULE(cinesched, m) {
  namespace py = pybind11;
  using namespace cinesched;
  using namespace cinesched::python;
  m.doc() =
      "cinesched: multi-image sort-last rendering of a simulation's own triangles, in situ.\n"
      "A Session lives across time steps on an mpi4py communicator; render() is collective.";

  if (import_mpi4py() < 0) throw py::error_already_set();

  error_type = PyErr_NewExceptionWithDoc(
      "cinesched.Error",
      "A failure of a collective call (Session, render, study; replay on this process), raised "
      "on every rank alike: kind ('bad_input', 'failed' or 'out_of_memory'), rank, task and "
      "message say what, where and why. The Session stays usable.",
      PyExc_RuntimeError, nullptr);
  if (error_type == nullptr) throw py::error_already_set();
  const py::tuple bases = py::make_tuple(py::handle(error_type), py::handle(PyExc_ValueError));
  argument_error_type = PyErr_NewExceptionWithDoc(
      "cinesched.ArgumentError",
      "A cinesched.Error of kind 'bad_input' (an argument, a file, a budget that is wrong on "
      "some rank), raised on every rank alike; also a ValueError.",
      bases.ptr(), nullptr);
  if (argument_error_type == nullptr) throw py::error_already_set();
  m.add_object("Error", py::handle(error_type));
  m.add_object("ArgumentError", py::handle(argument_error_type));
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      set_python_error(e, type_of(e));
    }
  });

  add_study_functions(m);

  m.def(
      "policies",
      [] {
        py::list names;
        for (const Policy& p : cinesched::policies()) names.append(std::string(p.name));
        return names;
      },
      "The policy names Session(policy=...) takes.");

  py::class_<View>(m, "View",
                   "One image to render: a camera and the Cinema phi, theta it is listed by.")
      .def(py::init(&make_view), py::arg("position"), py::arg("direction"), py::arg("up"),
           py::arg("fov_y_degrees") = 45.0f, py::arg("phi") = 0.0f, py::arg("theta") = 0.0f,
           "direction and up need not be unit or orthogonal: they are made so.")
      .def_property_readonly("position", [](const View& v) { return tuple3(v.camera.position); })
      .def_property_readonly("direction", [](const View& v) { return tuple3(v.camera.direction); })
      .def_property_readonly("up", [](const View& v) { return tuple3(v.camera.up); })
      .def_property_readonly("fov_y_degrees", [](const View& v) { return v.camera.fov_y_degrees; })
      .def_readonly("phi", &View::phi)
      .def_readonly("theta", &View::theta)
      .def("__repr__", [](const View& v) {
        return "View(phi=" + std::to_string(v.phi) + ", theta=" + std::to_string(v.theta) + ")";
      });

  m.def(
      "make_views",
      [](const std::string& camera, int count, py::handle bounds, py::object width,
         py::object height) {
        const CameraSetKind kind = parse_camera_set(camera);
        const Box box = box_argument(bounds, "bounds");
        if (width.is_none() && height.is_none()) return make_views(kind, count, box);
        if (width.is_none() || height.is_none())
          throw std::invalid_argument("make_views: give both width and height, or neither");
        return make_views(kind, count, box, argument<int>(width, "width", "an integer"),
                          argument<int>(height, "height", "an integer"));
      },
      py::arg("camera"), py::arg("count"), py::arg("bounds"), py::arg("width") = py::none(),
      py::arg("height") = py::none(),
      "count views of bounds from a camera set: 'cinema', 'inverse-cinema' or 'surface'. "
      "Without width and height the views frame images of any size.");

  py::class_<Decomposition>(
      m, "Decomposition", "The global grid of `cells` per axis over `bounds`, one block per rank.")
      .def(py::init([](int ranks, int cells, py::handle bounds) {
             return Decomposition(ranks, cells, box_argument(bounds, "bounds"));
           }),
           py::arg("ranks"), py::arg("cells"), py::arg("bounds"))
      .def_property_readonly("ranks", &Decomposition::ranks)
      .def_property_readonly("cells", &Decomposition::cells)
      .def_property_readonly("grid", &Decomposition::grid, "blocks per axis")
      .def("block_coords", &Decomposition::block_coords, py::arg("rank"))
      .def("cell_lo", &Decomposition::cell_lo, py::arg("rank"), "first global cell per axis")
      .def("cell_hi", &Decomposition::cell_hi, py::arg("rank"), "one past the last cell per axis");

  m.def(
      "marching_cubes",
      [](const Decomposition& d, int rank, py::handle values, float iso) {
        if (rank < 0 || rank >= d.ranks())
          throw py::value_error("rank must be in [0, " + std::to_string(d.ranks()) + ")");
        const auto lo = d.cell_lo(rank), hi = d.cell_hi(rank);
        const std::string wanted =
            "values must be a float32 array of shape (" + std::to_string(hi[0] - lo[0] + 1) + ", " +
            std::to_string(hi[1] - lo[1] + 1) + ", " + std::to_string(hi[2] - lo[2] + 1) + ")";
        if (!py::isinstance<py::array_t<float>>(values)) throw py::value_error(wanted);
        const auto array = py::reinterpret_borrow<py::array_t<float>>(values);
        if (array.ndim() != 3) throw py::value_error(wanted);
        for (int a = 0; a < 3; ++a)
          if (array.shape(a) != hi[a] - lo[a] + 1) throw py::value_error(wanted);
        const auto v = array.unchecked<3>();  // any strides: a view into a ghosted block will do
        const Box box = d.domain();
        // marching_cubes samples the block's grid points by position: back to indices.
        auto index = [&](float x, float b0, float b1, int a) {
          return py::ssize_t(std::lround((x - b0) / (b1 - b0) * float(d.cells()))) - lo[a];
        };
        TriangleMesh mesh;
        {
          py::gil_scoped_release nogil;
          mesh = marching_cubes(
              d, rank,
              [&](const Vec3& p) {
                return v(index(p.x, box.lo.x, box.hi.x, 0), index(p.y, box.lo.y, box.hi.y, 1),
                         index(p.z, box.lo.z, box.hi.z, 2));
              },
              iso);
        }
        return mesh_arrays(std::move(mesh));
      },
      py::arg("decomposition"), py::arg("rank"), py::arg("values"), py::arg("iso"),
      "The level set values == iso in rank's block, as (positions (N, 3) float32, indices "
      "(M, 3) uint32, scalars (N,) float32). values holds the block's grid points, cell_lo to "
      "cell_hi inclusive, indexed [x, y, z]; scalars are the library's synthetic field: "
      "replace them with your own. Neighbouring blocks' surfaces meet without cracks.");

  py::class_<PySession>(m, "Session",
                        "cinesched embedded in a time loop: one per communicator, across steps.")
      .def(py::init<py::object, const std::string&, int, py::object, const std::string&, bool>(),
           py::arg("comm"), py::kw_only(), py::arg("policy") = "no-gather", py::arg("threads") = 0,
           py::arg("budget_bytes") = py::none(), py::arg("compositor") = "direct-send",
           py::arg("log") = false,
           "Collective over comm (an mpi4py communicator; any MPI thread level: below "
           "MPI_THREAD_SERIALIZED call from the thread that initialised MPI). policy: one of "
           "policies(); threads: "
           "workers per rank, 0 = the node's cores divided among its ranks; budget_bytes: per "
           "rank for the images in flight, None = unlimited; compositor: 'direct-send', "
           "'binary-swap' or 'radix-k'; log: progress on stderr.")
      .def("add_cinema_sink", &PySession::add_cinema_sink, py::arg("path"), py::kw_only(),
           py::arg("restart_cycle") = py::none(),
           "One Cinema database at path across the steps (data.csv with a time column). "
           "restart_cycle=c continues the database at path, as a run restarted from a "
           "checkpoint at cycle c does: its rows of cycle c and later are dropped, the rest kept.")
      .def("add_callback", &PySession::add_callback, py::arg("fn"),
           py::arg("on_outcome") = py::none(),
           "fn(image: dict) for every final image, on the rank that owns it and on a worker "
           "thread of the Session, possibly several at once (each takes the GIL). The dict "
           "holds time, cycle, step, view, phi, theta, type and the pixels as new numpy "
           "arrays: depth (H, W) float32, and rgba (H, W, 4) uint8 for static images, scalar "
           "(H, W) and normal (H, W, 3) float32 for explorable ones. An exception in fn fails "
           "the step on every rank with a cinesched.Error whose __cause__ it is. "
           "on_outcome(step: int, succeeded: bool), if given, is called on every rank on the "
           "thread that called render() once the step's outcome is known: images of a step "
           "that then failed (succeeded False) are to be dropped.")
      .def("render", &PySession::render, py::arg("time"), py::arg("cycle"), py::arg("positions"),
           py::arg("indices"), py::kw_only(), py::arg("scalars") = py::none(),
           py::arg("bounds") = py::make_tuple(py::make_tuple(-1, -1, -1), py::make_tuple(1, 1, 1)),
           py::arg("views") = py::none(), py::arg("camera") = "cinema",
           py::arg("count") = py::none(), py::arg("width") = 512, py::arg("height") = 512,
           py::arg("type") = "static", py::arg("colouring") = py::none(),
           py::arg("geometry_changed") = true, py::arg("time_budget_seconds") = 0.0,
           "Renders one step (collective) and returns its report as a dict. positions (N, 3) "
           "float32, indices (M, 3) uint32 and scalars (N,) float32 are this rank's triangles, "
           "read in place during the call; everything else must be the same on every rank. "
           "views: a list of View, or camera + count for a camera set of bounds. colouring: "
           "(lo, hi) colours static images by the scalar. geometry_changed=False reuses this "
           "rank's previous triangles (positions and indices may be None). Raises "
           "cinesched.Error on every rank if the step failed anywhere.")
      .def_property_readonly("threads", &PySession::threads)
      .def("close", &PySession::close, "Ends the Session now (collective).")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](PySession& s, py::args) {
        s.close();
        return false;
      });
}
