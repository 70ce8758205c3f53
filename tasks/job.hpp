#pragma once
/// @brief Job: everything a run needs to know, before any policy looks at it.
#include <cstdint>
#include <filesystem>
#include <string>

#include <memory>

#include "composite/compositor.hpp"
#include "render/camera.hpp"
#include "render/image.hpp"
#include "render/workload.hpp"
#include "runtime/memory_budget.hpp"

namespace cinesched {

struct MeasuredRun;

struct Job {
  WorkloadSpec workload;
  int cells = 64;  // per axis of the whole domain
  CameraSetKind camera = CameraSetKind::cinema;
  int images = 20;
  int width = 256;
  int height = 256;
  ImageType type = ImageType::static_color;
  CompositeOptions compositor;
  std::uint64_t budget_bytes = kUnlimitedBytes;  // per rank
  /// An earlier run of this job (--costs: a trace, run.json or synth-trace),
  /// whose costs `adaptive` replays; see tasks/measured_run.hpp.
  std::shared_ptr<const MeasuredRun> measured;
  std::filesystem::path out;  // Cinema database directory; empty = keep images in memory

  std::uint64_t image_bytes() const { return cinesched::image_bytes(type, width, height); }
};

/// The whole-domain box every workload and camera set is defined over.
Box job_domain();

}  // namespace cinesched
