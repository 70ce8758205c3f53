#pragma once
/// @brief cinesched: the one header an embedding application includes,
/// as <cinesched/cinesched.hpp>, with the target cinesched::cinesched.
///
/// Example (every rank of `comm`; docs/API.md has the whole program):
///   cinesched::Session session(comm);  // policy no-gather, as SessionOptions says
///   session.add_sink(std::make_shared<cinesched::CinemaSink>("out/run.cdb"));
///   cinesched::StepInput step;
///   step.time = t;
///   step.mesh = {positions, indices, scalars};  // this rank's triangles
///   step.bounds = global_box;                   // fixed across steps
///   step.views = cinesched::make_views(cinesched::CameraSetKind::cinema, 20, global_box);
///   session.render(step);  // throws cinesched::Error on every rank if it failed anywhere
///
/// It includes every installed header: the Session and its step input, the
/// sinks, the policies by name, camera sets, the isosurface of a host's grid,
/// and the observers (TraceRecorder, ProgressLogger). None of them includes
/// a header of the library's dependencies other than <mpi.h>.
#include <cinesched/composite/compositor.hpp>
#include <cinesched/policies/policy.hpp>
#include <cinesched/render/camera.hpp>
#include <cinesched/render/colour_map.hpp>
#include <cinesched/render/decomposition.hpp>
#include <cinesched/render/geometry.hpp>
#include <cinesched/render/image.hpp>
#include <cinesched/render/isosurface.hpp>
#include <cinesched/render/normal_encoding.hpp>
#include <cinesched/runtime/comm.hpp>
#include <cinesched/runtime/error.hpp>
#include <cinesched/runtime/logger.hpp>
#include <cinesched/runtime/memory_budget.hpp>
#include <cinesched/runtime/observer.hpp>
#include <cinesched/runtime/plan.hpp>
#include <cinesched/runtime/progress.hpp>
#include <cinesched/runtime/trace.hpp>
#include <cinesched/session/session.hpp>
#include <cinesched/tasks/cinema_sink.hpp>
#include <cinesched/tasks/image_sink.hpp>
#include <cinesched/tasks/policy.hpp>
#include <cinesched/tasks/step_input.hpp>
