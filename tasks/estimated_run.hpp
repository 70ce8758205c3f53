#pragma once
/// @brief estimated_run: the costs of a job nobody measured yet, in the shape replay reads.
///
/// Every R(p,i) the same (each rank traces every pixel's ray: a miss costs
/// little less than a hit, ~30 Mrays/s per core with Embree), each rank's
/// sub-image covering 1/P^(2/3) of the frame (a block of a cube of P blocks,
/// seen whole), writes at the encoders' rate on this VM (8 ns per pixel for
/// a PNG, 27 ns for an explorable OpenEXR).
/// Crude on purpose: `--costs` with a measured run replaces it.
#include "tasks/measured_run.hpp"

namespace cinesched {

MeasuredRun estimated_run(const PlanRequest& request);

}  // namespace cinesched
