#pragma once
/// @brief Exchange: nonblocking sends and receives of encoded pixel messages, counted in stats.
#include <mpi.h>

#include <climits>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "composite/active_pixels.hpp"
#include "composite/buffer_pool.hpp"
#include "composite/compositor.hpp"
#include "runtime/comm.hpp"

namespace cinesched {

inline int as_count(std::size_t words) {
  // Checked before any message is posted (see multi_composite); an overflow
  // here would be a bug in the layout.
  if (words > std::size_t(INT_MAX)) throw std::length_error("composite message over INT_MAX words");
  return int(words);
}

/// Encodes `src` into a pool buffer sized for the worst case, so encoding
/// never reallocates.
inline PooledBuffer encode_pooled(std::span<const PixelSegment> src, int planes) {
  std::size_t pixels = 0;
  for (const PixelSegment& s : src) pixels += s.count;
  PooledBuffer message(max_encoded_words(pixels, planes));
  encode_active_pixels(src, planes, message.words());
  return message;
}

/// Owns the buffers of its pending sends until wait_sends().
class Exchange {
 public:
  // No waiting destructor: sends are only left pending on the way to abort,
  // where waiting for a peer that failed would hang instead.
  Exchange(const Comm& comm, CompositeStats& stats) : comm_(comm), stats_(stats) {}

  void send(PooledBuffer message, int to, int tag) {
    outbox_.push_back(std::move(message));
    MPI_Request request;
    const WordBuffer& m = outbox_.back().words();
    check_mpi(
        MPI_Isend(m.data(), as_count(m.size()), MPI_UINT32_T, to, tag, comm_.handle(), &request),
        "MPI_Isend");
    sends_.push_back(request);
    stats_.bytes_sent += m.size() * sizeof(std::uint32_t);
  }

  // Posts a receive of at most `capacity` words into `buffer`.
  MPI_Request receive(PooledBuffer& buffer, std::size_t capacity, int from, int tag) {
    buffer = PooledBuffer(capacity);
    MPI_Request request;
    check_mpi(MPI_Irecv(buffer.words().data(), as_count(capacity), MPI_UINT32_T, from, tag,
                        comm_.handle(), &request),
              "MPI_Irecv");
    return request;
  }

  // Trims `buffer` to the message that arrived and counts it.
  void arrived(PooledBuffer& buffer, const MPI_Status& status) {
    int count = 0;
    check_mpi(MPI_Get_count(&status, MPI_UINT32_T, &count), "MPI_Get_count");
    buffer.words().resize(std::size_t(count));
    stats_.bytes_received += std::size_t(count) * sizeof(std::uint32_t);
  }

  void wait_sends() {
    if (sends_.empty()) return;
    MPI_Waitall(int(sends_.size()), sends_.data(), MPI_STATUSES_IGNORE);
    sends_.clear();
    outbox_.clear();
  }

  const Comm& comm() const { return comm_; }

 private:
  const Comm& comm_;
  CompositeStats& stats_;
  std::vector<PooledBuffer> outbox_;
  std::vector<MPI_Request> sends_;
};

}  // namespace cinesched
