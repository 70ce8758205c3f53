#pragma once
// The step the Session benches hand in: a rank's mesh seen from a cinema
// camera set, coloured by its scalar.
#include "render/camera.hpp"
#include "tasks/step_input.hpp"

namespace cinesched::bench {

/// `mesh` in `box` from `views` cinema views of size x size pixels, static
/// images coloured by the scalar over -1..1; time, cycle and
/// geometry_changed are the caller's to set per step.
inline StepInput cinema_step(const TriangleMesh& mesh, const Box& box, int views, int size) {
  StepInput step;
  step.bounds = box;
  step.views = make_views(CameraSetKind::cinema, views, box, size, size);
  step.width = step.height = size;
  step.colouring = {.enabled = true, .lo = -1, .hi = 1};
  step.mesh = mesh.view();
  return step;
}

}  // namespace cinesched::bench
