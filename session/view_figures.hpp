#pragma once
/// @brief ViewFigures: a step's per-view figures of every rank, gathered in one collective.
///
/// What the Session learns from (per-view render costs and pixels, for
/// learning policies and time budgets) and what run.json records per rank
/// are the same arrays; they travel together, once.
#include <cstdint>
#include <vector>

#include "runtime/comm.hpp"

namespace cinesched {

/// Per view of a step: one rank's (`views` values each), or every rank's
/// once gathered, rank-major ([rank * views + view]).
struct ViewFigures {
  std::vector<double> render_seconds;
  std::vector<std::uint64_t> active_pixels;   // of the sub-image
  std::vector<std::uint64_t> written_pixels;  // of its written span (Image::written_span)
  std::vector<std::uint64_t> written_first;   // that span's first pixel
  std::vector<std::uint64_t> drawn_pixels;    // of the bands of rows it drew (Image::drawn)
};

/// Every rank's `mine`, each array of `views` values, on every rank (collective).
ViewFigures allgather_view_figures(const Comm& comm, const ViewFigures& mine, int views);

}  // namespace cinesched
