#include "render/decomposition.hpp"

#include <cstdint>
#include <stdexcept>
#include <string>

namespace cinesched {

std::array<int, 3> factor_ranks(int ranks) {
  if (ranks < 1) throw std::invalid_argument("ranks must be >= 1, got " + std::to_string(ranks));
  // Minimising a + b + c for a * b * c = ranks minimises the surface of a
  // block, hence the balanced workload's triangles and the compositing
  // footprint; ties go to the flatter split so the result is unique.
  std::array<int, 3> best{ranks, 1, 1};
  for (int c = 1; c * c * c <= ranks; ++c) {
    if (ranks % c != 0) continue;
    const int rest = ranks / c;
    for (int b = c; b * b <= rest; ++b) {
      if (rest % b != 0) continue;
      const int a = rest / b;
      if (a + b + c < best[0] + best[1] + best[2]) best = {a, b, c};
    }
  }
  return best;
}

Decomposition::Decomposition(int ranks, int cells, Box domain)
    : ranks_(ranks), cells_(cells), domain_(domain), grid_(factor_ranks(ranks)) {
  if (cells < grid_[0]) {
    throw std::invalid_argument("cells per axis (" + std::to_string(cells) +
                                ") must be at least the largest block-grid factor (" +
                                std::to_string(grid_[0]) + ") of " + std::to_string(ranks) +
                                " ranks");
  }
  if (!(domain.lo.x < domain.hi.x && domain.lo.y < domain.hi.y && domain.lo.z < domain.hi.z)) {
    throw std::invalid_argument("domain must have lo < hi on every axis");
  }
}

std::array<int, 3> Decomposition::block_coords(int rank) const {
  return {rank % grid_[0], (rank / grid_[0]) % grid_[1], rank / (grid_[0] * grid_[1])};
}

std::array<int, 3> Decomposition::cell_lo(int rank) const {
  const auto b = block_coords(rank);
  std::array<int, 3> lo{};
  // 64-bit product: cells * block index can exceed 2^31 for large studies.
  for (int a = 0; a < 3; ++a) lo[a] = int(std::int64_t(b[a]) * cells_ / grid_[a]);
  return lo;
}

std::array<int, 3> Decomposition::cell_hi(int rank) const {
  const auto b = block_coords(rank);
  std::array<int, 3> hi{};
  for (int a = 0; a < 3; ++a) hi[a] = int(std::int64_t(b[a] + 1) * cells_ / grid_[a]);
  return hi;
}

Vec3 Decomposition::vertex(int i, int j, int k) const {
  // Evaluated in double from the global index alone and rounded once, so the
  // float is a pure function of (index, cells, domain): ranks agree bitwise,
  // and index `cells` lands exactly on domain.hi.
  auto at = [this](float lo, float hi, int n) {
    return float(double(lo) + (double(hi) - double(lo)) * double(n) / double(cells_));
  };
  return {at(domain_.lo.x, domain_.hi.x, i), at(domain_.lo.y, domain_.hi.y, j),
          at(domain_.lo.z, domain_.hi.z, k)};
}

Box Decomposition::bounds(int rank) const {
  const auto lo = cell_lo(rank);
  const auto hi = cell_hi(rank);
  return {vertex(lo[0], lo[1], lo[2]), vertex(hi[0], hi[1], hi[2])};
}

}  // namespace cinesched
