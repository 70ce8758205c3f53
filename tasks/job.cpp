#include "tasks/job.hpp"

#include <fmt/format.h>

#include <array>
#include <charconv>
#include <stdexcept>

#include "render/decomposition.hpp"

namespace cinesched {

Box job_domain() { return Box{{-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 1.0f}}; }

PlanRequest Job::plan_request(int ranks) const {
  return {.ranks = ranks,
          .images = images,
          .width = width,
          .height = height,
          .type = type,
          .compositor = compositor,
          .budget_bytes = budget_bytes,
          .measured = measured};
}

Job job_of_request(const PlanRequest& request) {
  Job job;
  job.images = request.images;
  job.width = request.width;
  job.height = request.height;
  job.type = request.type;
  job.compositor = request.compositor;
  job.budget_bytes = request.budget_bytes;
  return job;
}

Job job_from_factors(const JobFactors& f) {
  Job job;
  job.workload = parse_workload(f.workload);
  job.camera = parse_camera_set(f.camera);
  job.images = f.images;
  job.type = f.type == "explorable" ? ImageType::explorable : ImageType::static_color;
  if (!parse_resolution(f.resolution, job.width, job.height)) {
    throw std::invalid_argument("--resolution: expected WxH, got '" + f.resolution + "'");
  }
  job.cells = f.cells;
  job.compositor.algorithm = parse_compositor(f.compositor);
  job.budget_bytes = parse_bytes(f.budget);
  return job;
}

bool parse_resolution(const std::string& text, int& w, int& h) {
  auto x = text.find('x');
  if (x == std::string::npos) return false;
  auto a = std::from_chars(text.data(), text.data() + x, w);
  auto b = std::from_chars(text.data() + x + 1, text.data() + text.size(), h);
  return a.ec == std::errc() && a.ptr == text.data() + x && b.ec == std::errc() &&
         b.ptr == text.data() + text.size() && w >= 1 && h >= 1 && w <= kMaxImageSide &&
         h <= kMaxImageSide;
}

std::string cells_problem(int cells, int ranks) {
  if (cells > kMaxCells) return fmt::format("--cells: {} is more than {}", cells, kMaxCells);
  const std::array<int, 3> grid = factor_ranks(ranks);
  if (cells >= grid[0]) return {};
  return fmt::format(
      "--cells: {} is fewer than the {} blocks along the longest axis of the block grid of {} "
      "ranks ({}x{}x{}), and every block needs a cell per axis; allowed for {} ranks: {}..{}",
      cells, grid[0], ranks, grid[0], grid[1], grid[2], ranks, grid[0], kMaxCells);
}

}  // namespace cinesched
