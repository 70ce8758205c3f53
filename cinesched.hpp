#pragma once
/// @brief cinesched: the one header an embedding application includes,
/// as <cinesched/cinesched.hpp>, with the target cinesched::cinesched.
///
/// Example (every rank of `comm`; docs/API.md has the whole program):
///   cinesched::Session session(comm, {.policy = cinesched::find_policy("no-gather")});
///   session.add_sink(std::make_shared<cinesched::CinemaSink>("out/run.cdb"));
///   cinesched::StepInput step;
///   step.time = t;
///   step.mesh = {positions, indices, scalars};  // this rank's triangles
///   step.bounds = global_box;                   // fixed across steps
///   step.views = cinesched::make_views(cinesched::CameraSetKind::cinema, 20, global_box);
///   session.render(step);  // throws cinesched::Error on every rank if it failed anywhere
///
/// The engine under the Session (Plan, Executor, the policies, run_job for
/// the CLI's batch runs) is included too, for hosts that drive it directly.
#include "policies/policy.hpp"
#include "render/camera.hpp"
#include "render/decomposition.hpp"
#include "render/isosurface.hpp"
#include "runtime/comm.hpp"
#include "runtime/error.hpp"
#include "runtime/executor.hpp"
#include "runtime/plan.hpp"
#include "runtime/trace.hpp"
#include "tasks/cinema_sink.hpp"
#include "tasks/image_sink.hpp"
#include "tasks/job.hpp"
#include "tasks/plan_builder.hpp"
#include "tasks/run_job.hpp"
#include "tasks/session.hpp"
#include "tasks/step_input.hpp"
