#pragma once
/// @brief Job: everything a run needs to know, before any policy looks at it.
#include <cstdint>
#include <filesystem>
#include <string>

#include "composite/compositor.hpp"
#include <optional>

#include "tasks/cost_table.hpp"
#include "render/camera.hpp"
#include "render/image.hpp"
#include "render/workload.hpp"
#include "runtime/memory_budget.hpp"

namespace cinesched {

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
  std::optional<CostTable> measured_costs;  // from an earlier run.json, for `adaptive`
  std::filesystem::path out;  // Cinema database directory; empty = keep images in memory

  std::uint64_t image_bytes() const { return cinesched::image_bytes(type, width, height); }
};

/// The whole-domain box every workload and camera set is defined over.
Box job_domain();

}  // namespace cinesched
