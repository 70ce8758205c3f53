#include "tasks/job.hpp"

namespace cinesched {

Box job_domain() { return Box{{-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 1.0f}}; }

}  // namespace cinesched
