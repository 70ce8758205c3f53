#include "session/view_figures.hpp"

#include <stdexcept>

namespace cinesched {

ViewFigures allgather_view_figures(const Comm& comm, const ViewFigures& mine, int views) {
  const std::size_t n = std::size_t(views), P = std::size_t(comm.size());
  if (mine.render_seconds.size() != n || mine.active_pixels.size() != n ||
      mine.written_pixels.size() != n || mine.written_first.size() != n ||
      mine.drawn_pixels.size() != n) {
    throw std::invalid_argument("allgather_view_figures: every array needs one value per view");
  }
  // One message of doubles: pixel counts and indices stay exact below 2^53.
  constexpr std::size_t kArrays = 5;
  std::vector<double> packed(kArrays * n);
  for (std::size_t i = 0; i < n; ++i) {
    packed[i] = mine.render_seconds[i];
    packed[n + i] = double(mine.active_pixels[i]);
    packed[2 * n + i] = double(mine.written_pixels[i]);
    packed[3 * n + i] = double(mine.written_first[i]);
    packed[4 * n + i] = double(mine.drawn_pixels[i]);
  }
  std::vector<double> all(packed.size() * P);
  check_mpi(MPI_Allgather(packed.data(), int(packed.size()), MPI_DOUBLE, all.data(),
                          int(packed.size()), MPI_DOUBLE, comm.handle()),
            "MPI_Allgather");
  ViewFigures out;
  out.render_seconds.reserve(n * P);
  out.active_pixels.reserve(n * P);
  out.written_pixels.reserve(n * P);
  out.written_first.reserve(n * P);
  out.drawn_pixels.reserve(n * P);
  for (std::size_t p = 0; p < P; ++p) {
    const double* of_p = &all[p * kArrays * n];
    for (std::size_t i = 0; i < n; ++i) {
      out.render_seconds.push_back(of_p[i]);
      out.active_pixels.push_back(std::uint64_t(of_p[n + i]));
      out.written_pixels.push_back(std::uint64_t(of_p[2 * n + i]));
      out.written_first.push_back(std::uint64_t(of_p[3 * n + i]));
      out.drawn_pixels.push_back(std::uint64_t(of_p[4 * n + i]));
    }
  }
  return out;
}

}  // namespace cinesched
