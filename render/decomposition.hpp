#pragma once
/// @brief Decomposition: the fixed global cell grid split into P blocks.
///
/// The global domain and its cell count never change with P, so workloads
/// whose geometry is defined on the global grid (imbalanced, slice,
/// isosurface, mesh) are the same scene at every rank count.
#include <array>

#include <cinesched/render/geometry.hpp>

namespace cinesched {

/// Near-cubic factorisation of `ranks` into three factors, largest first
/// (8 -> {2,2,2}, 12 -> {3,2,2}, 7 -> {7,1,1}).
std::array<int, 3> factor_ranks(int ranks);

class Decomposition {
 public:
  /// `cells` per axis over the whole `domain`, split into `ranks` blocks.
  Decomposition(int ranks, int cells, Box domain);

  int ranks() const { return ranks_; }
  int cells() const { return cells_; }
  const Box& domain() const { return domain_; }
  std::array<int, 3> grid() const { return grid_; }
  /// Block coordinates of `rank` in the block grid (x fastest).
  std::array<int, 3> block_coords(int rank) const;
  /// Global cell index range [lo, hi) of `rank` along each axis.
  std::array<int, 3> cell_lo(int rank) const;
  std::array<int, 3> cell_hi(int rank) const;
  /// World-space position of global grid vertex (i, j, k); the same float for
  /// the same index whichever rank asks, so shared geometry matches bitwise.
  Vec3 vertex(int i, int j, int k) const;
  Box bounds(int rank) const;

 private:
  int ranks_, cells_;
  Box domain_;
  std::array<int, 3> grid_;
};

}  // namespace cinesched
