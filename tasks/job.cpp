#include "tasks/job.hpp"

#include <fmt/format.h>

#include <array>
#include <charconv>

#include "render/decomposition.hpp"

namespace cinesched {

Box job_domain() { return Box{{-1.0f, -1.0f, -1.0f}, {1.0f, 1.0f, 1.0f}}; }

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
