#pragma once
/// @brief cinesched: the one header an embedding application includes.
///
/// Example (every rank of `comm`):
///   cinesched::Job job;              // scene, views, image type, budget, output
///   job.images = 40;
///   job.out = "out/db.cdb";
///   auto planned = cinesched::find_policy("no-gather").make_plan(job, comm_size);
///   cinesched::run_job(job, planned.plan, cinesched::Comm(comm), {.policy = "no-gather"});
#include "policies/policy.hpp"
#include "runtime/comm.hpp"
#include "runtime/executor.hpp"
#include "runtime/plan.hpp"
#include "runtime/trace.hpp"
#include "tasks/job.hpp"
#include "tasks/plan_builder.hpp"
#include "tasks/run_job.hpp"
