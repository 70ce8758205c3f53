#pragma once
/// @brief Exchange: nonblocking sends and receives of encoded pixel messages, counted in stats.
///
/// A pixel range goes as a series of chunk messages of at most
/// CompositeContext::chunk_words() words each, never as one message: a buffer above
/// glibc's mmap threshold (32 MiB at most) is mapped afresh and faults in on
/// every use, and chunks of one size let every phase (swap rounds,
/// redistribution, gather) reuse the same pool buffers. Sender and receiver
/// cut a range into the same chunks, and MPI keeps the order of messages with
/// one source and tag, so the c-th receive posted gets the c-th chunk.
#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <limits>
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

/// Pixels per chunk message with `planes` payload planes.
inline std::size_t chunk_pixels(std::size_t chunk_words, int planes) {
  const std::size_t words = chunk_words - max_encoded_words(0, planes);
  return std::max<std::size_t>(1, words / std::size_t(1 + planes));
}

/// Calls fn(first, last) for each chunk of the pixel range [first, last), in order.
template <class Fn>
void for_each_chunk(std::size_t chunk_words, std::size_t first, std::size_t last, int planes,
                    Fn fn) {
  const std::size_t step = chunk_pixels(chunk_words, planes);
  for (std::size_t at = first; at < last;) {
    const std::size_t next = std::min(last, at + step);
    fn(at, next);
    at = next;
  }
}

/// One posted chunk receive: pixels [first, last) of the sender's range.
struct ChunkArrival {
  std::size_t first = 0;
  std::size_t last = 0;
  PooledBuffer buffer;
};

/// Encodes `src` into a pool buffer sized for the worst case, so encoding
/// never reallocates.
inline PooledBuffer encode_pooled(BufferPool& pool, std::span<const PixelSegment> src, int planes) {
  std::size_t pixels = 0;
  for (const PixelSegment& s : src) pixels += s.count;
  PooledBuffer message(pool, max_encoded_words(pixels, planes));
  encode_active_pixels(src, planes, message.words());
  return message;
}

/// Owns the buffers of its pending sends until they complete.
class Exchange {
 public:
  /// With `max_pending`, a send first waits for the oldest pending ones until
  /// fewer are left, so a sender holds that many buffers at most; only safe
  /// where the receiver never waits for this rank's later messages first.
  // No waiting destructor: sends are only left pending on the way to abort,
  // where waiting for a peer that failed would hang instead.
  Exchange(CompositeContext& context, CompositeStats& stats,
           std::size_t max_pending = std::numeric_limits<std::size_t>::max())
      : new_image(context.new_image),
        comm_(context.comm()),
        pool_(context.pool()),
        chunk_words_(context.chunk_words()),
        stats_(stats),
        max_pending_(std::max<std::size_t>(1, max_pending)) {}

  void send(PooledBuffer message, int to, int tag) {
    bound_sends();
    outbox_.push_back(std::move(message));
    MPI_Request request;
    const WordBuffer& m = outbox_.back().words();
    check_mpi(
        MPI_Isend(m.data(), as_count(m.size()), MPI_UINT32_T, to, tag, comm_.handle(), &request),
        "MPI_Isend");
    sends_.push_back(request);
    stats_.bytes_sent += m.size() * sizeof(std::uint32_t);
  }

  /// Sends the pixel range [first, last) as chunk messages; segments(a, b)
  /// gives the pixels [a, b) as a std::vector<PixelSegment>.
  template <class Segments>
  void send_chunks(std::size_t first, std::size_t last, int planes, Segments segments, int to,
                   int tag) {
    for_each_chunk(chunk_words_, first, last, planes, [&](std::size_t a, std::size_t b) {
      bound_sends();  // before encoding, so that a finished send's buffer is reused
      send(encode_pooled(pool_, segments(a, b), planes), to, tag);
    });
  }

  /// Posts the receives of send_chunks(first, last, planes, ..., this rank,
  /// tag) on rank `from`, appending one arrival and request per chunk.
  void receive_chunks(std::size_t first, std::size_t last, int planes, int from, int tag,
                      std::vector<ChunkArrival>& arrivals, std::vector<MPI_Request>& requests) {
    for_each_chunk(chunk_words_, first, last, planes, [&](std::size_t a, std::size_t b) {
      arrivals.push_back({a, b, {}});
      requests.push_back(
          receive(arrivals.back().buffer, max_encoded_words(b - a, planes), from, tag));
    });
  }

  // Posts a receive of at most `capacity` words into `buffer`.
  MPI_Request receive(PooledBuffer& buffer, std::size_t capacity, int from, int tag) {
    buffer = PooledBuffer(pool_, capacity, BufferUse::receive);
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

  // Waits for whichever chunk of `inbox` arrives next, trims and counts it,
  // and returns its index: chunks are composited in arrival order.
  std::size_t next_arrival(std::vector<MPI_Request>& requests, std::vector<ChunkArrival>& inbox) {
    int index = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(requests.size()), requests.data(), &index, &status), "MPI_Waitany");
    arrived(inbox[std::size_t(index)].buffer, status);
    return std::size_t(index);
  }

  void wait_sends() {
    if (sends_.empty()) return;
    MPI_Waitall(int(sends_.size()), sends_.data(), MPI_STATUSES_IGNORE);
    sends_.clear();
    outbox_.clear();
    oldest_ = 0;
  }

  const Comm& comm() const { return comm_; }
  BufferPool& pool() { return pool_; }
  std::size_t chunk_words() const { return chunk_words_; }
  const std::function<Image(ImageType, int, int)>& new_image;

 private:
  void bound_sends() {
    while (sends_.size() - oldest_ >= max_pending_) {
      check_mpi(MPI_Wait(&sends_[oldest_], MPI_STATUS_IGNORE), "MPI_Wait");
      outbox_[oldest_] = PooledBuffer();  // back to the pool for the next message
      ++oldest_;
    }
  }

  const Comm& comm_;
  BufferPool& pool_;
  const std::size_t chunk_words_;
  CompositeStats& stats_;
  std::vector<PooledBuffer> outbox_;
  std::vector<MPI_Request> sends_;
  std::size_t max_pending_;
  std::size_t oldest_ = 0;  // sends before it have completed
};

}  // namespace cinesched
