// allgather_view_figures under mpiexec: every rank holds every rank's five
// per-view arrays in rank-major order, pixel counts exact beyond 32 bits.
#include "session/view_figures.hpp"

#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <stdexcept>

namespace cinesched {
namespace {

constexpr int kViews = 5;

// Rank p's figures of view i, each array distinct so that a swap shows.
ViewFigures figures_of(int p) {
  ViewFigures f;
  for (int i = 0; i < kViews; ++i) {
    f.render_seconds.push_back(0.5 * p + 0.125 * i);
    f.active_pixels.push_back(std::uint64_t(1000 * p + i));
    f.written_pixels.push_back((std::uint64_t(1) << 40) + std::uint64_t(7 * p + i));
    f.written_first.push_back(std::uint64_t(p) * std::uint64_t(i) + 3);
    f.drawn_pixels.push_back((std::uint64_t(3) << 36) + std::uint64_t(11 * p + 2 * i));
  }
  return f;
}

TEST(ViewFigures, EveryRankHoldsEveryRanksArraysRankMajor) {
  const Comm comm(MPI_COMM_WORLD);
  const ViewFigures all = allgather_view_figures(comm, figures_of(comm.rank()), kViews);
  const std::size_t n = std::size_t(comm.size()) * kViews;
  ASSERT_EQ(all.render_seconds.size(), n);
  ASSERT_EQ(all.active_pixels.size(), n);
  ASSERT_EQ(all.written_pixels.size(), n);
  ASSERT_EQ(all.written_first.size(), n);
  ASSERT_EQ(all.drawn_pixels.size(), n);
  for (int p = 0; p < comm.size(); ++p) {
    const ViewFigures want = figures_of(p);
    for (int i = 0; i < kViews; ++i) {
      const std::size_t at = std::size_t(p) * kViews + i;
      EXPECT_EQ(all.render_seconds[at], want.render_seconds[i]) << p << "," << i;
      EXPECT_EQ(all.active_pixels[at], want.active_pixels[i]) << p << "," << i;
      EXPECT_EQ(all.written_pixels[at], want.written_pixels[i]) << p << "," << i;
      EXPECT_EQ(all.written_first[at], want.written_first[i]) << p << "," << i;
      EXPECT_EQ(all.drawn_pixels[at], want.drawn_pixels[i]) << p << "," << i;
    }
  }
}

TEST(ViewFigures, ArraysOfAnotherLengthAreRefusedBeforeAnyMessage) {
  const Comm comm(MPI_COMM_WORLD);
  ViewFigures short_one = figures_of(comm.rank());
  short_one.written_first.pop_back();
  EXPECT_THROW(allgather_view_figures(comm, short_one, kViews), std::invalid_argument);
}

}  // namespace
}  // namespace cinesched
