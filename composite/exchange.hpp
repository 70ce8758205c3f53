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
///
/// A chunk whose pixels are all active (its message would be raw: every
/// pixel, no runs) is not copied into a message: a short header goes in its
/// place, [kDirectMarker, count, sequence, planes, segments, their counts],
/// and the depth and each payload plane of each segment follow as their own
/// messages straight from the image or strip they lie in, on a tag of their
/// own (kDirectTag + sequence). The receiver, on the header, receives them
/// into the buffer the header arrived in, laid out as the raw message, so
/// that what it hands on is an ordinary message. On one node Open MPI copies
/// a large contiguous message once, from the sender's memory into the
/// receiver's, so a dense chunk is copied once instead of twice; this was a
/// fifth of a dense batch's time. Where a dense chunk is the first to reach
/// a part of the receiver's own output (a final part, a gathered image, or the
/// last round of a part in its own images), its pixels are received straight
/// into that output (arrived_into).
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

/// The header of a chunk sent straight from its pixels (see above).
inline constexpr std::uint32_t kDirectMarker = 0xFFFFFFFEu;
/// Words of that header before the segment counts.
inline constexpr std::size_t kDirectHeaderWords = 5;
/// At most this many segments a direct chunk (more go encoded)...
inline constexpr std::size_t kDirectMaxSegments = 16;
/// ...and at least this many pixels: below, a copy costs less than messages.
inline constexpr std::size_t kDirectMinPixels = 256;
/// Tags of the direct chunks' pixel messages: kDirectTag + sequence, with
/// every other tag of the compositors below it.
inline constexpr int kDirectTag = 1 << 14;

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
        max_pending_(std::max<std::size_t>(1, max_pending)),
        next_sequence_(std::size_t(comm_.size()), 0) {
    // Sequences wrap after direct_span_ chunks to one peer; a span that
    // small could meet a chunk still in flight, so below it chunks go encoded.
    void* value = nullptr;
    int found = 0;
    MPI_Comm_get_attr(comm_.handle(), MPI_TAG_UB, &value, &found);
    const long tag_ub = found && value != nullptr ? long(*static_cast<int*>(value)) : 32767;
    direct_span_ = tag_ub - kDirectTag >= (1L << 20) ? std::uint32_t(tag_ub - kDirectTag) : 0;
  }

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
      const std::vector<PixelSegment> pixels = segments(a, b);
      if (direct_span_ > 0 && b - a >= kDirectMinPixels && pixels.size() <= kDirectMaxSegments &&
          all_active(pixels)) {
        send_direct(pixels, b - a, planes, to, tag);
      } else {
        send(encode_pooled(pool_, pixels, planes), to, tag);
      }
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

  // Trims `buffer` to the message that arrived and counts it; a direct
  // chunk's header is completed into the raw message it stands for, its
  // pixels received into the buffer (whose capacity the receive posted).
  void arrived(PooledBuffer& buffer, const MPI_Status& status) {
    receive_direct(buffer, status, nullptr, 0);
  }

  // The same for a chunk whose pixels are only to be written to `into` (a
  // final part, decoded onto whatever its image held): a direct chunk's
  // pixels are received there, with no copy through the buffer, and then
  // true is returned; otherwise the buffer holds the message, to decode.
  bool arrived_into(PooledBuffer& buffer, const MPI_Status& status, const PixelSegmentRef& into,
                    int planes) {
    return receive_direct(buffer, status, &into, planes);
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
  // Trims and counts; for a direct chunk, receives its pixels into `into`
  // (true) or completes the buffer into its raw message (false).
  bool receive_direct(PooledBuffer& buffer, const MPI_Status& status, const PixelSegmentRef* into,
                      int into_planes) {
    int count = 0;
    check_mpi(MPI_Get_count(&status, MPI_UINT32_T, &count), "MPI_Get_count");
    WordBuffer& words = buffer.words();
    const std::size_t capacity = words.size();
    words.resize(std::size_t(count));
    stats_.bytes_received += std::size_t(count) * sizeof(std::uint32_t);
    if (words.empty() || words[0] != kDirectMarker) return false;
    if (words.size() < kDirectHeaderWords || words.size() != kDirectHeaderWords + words[4] ||
        words[4] > kDirectMaxSegments) {
      throw std::runtime_error("malformed direct chunk header");
    }
    const std::size_t pixels = words[1];
    const int planes = int(words[3]);
    const std::size_t raw = max_encoded_words(pixels, planes);
    std::size_t sum = 0;
    for (std::size_t s = 0; s < words[4]; ++s) sum += words[kDirectHeaderWords + s];
    if (planes < 0 || planes > 8 || sum != pixels || raw > capacity ||
        (into != nullptr && (into->count != pixels || into_planes != planes))) {
      throw std::runtime_error("malformed direct chunk header");
    }
    const int tag = kDirectTag + int(words[2]);
    std::vector<std::size_t> counts(words.begin() + kDirectHeaderWords, words.end());
    // Where plane k (0: depth) of the chunk goes.
    auto plane = [&](int k) -> std::uint32_t* {
      if (into == nullptr) return words.data() + max_encoded_words(0, planes) + k * pixels;
      if (k == 0) return reinterpret_cast<std::uint32_t*>(into->pixels.depth);
      return into->pixels.payload + std::size_t(k - 1) * into->pixels.plane_stride;
    };
    if (into == nullptr) {
      words.resize(raw);
      words[0] = kRawMessageMarker;
      words[1] = std::uint32_t(pixels);
    }
    std::vector<MPI_Request> requests;
    for (int k = 0; k <= planes; ++k) {
      std::uint32_t* at = plane(k);
      for (const std::size_t n : counts) {
        requests.emplace_back();
        check_mpi(MPI_Irecv(at, as_count(n), MPI_UINT32_T, status.MPI_SOURCE, tag, comm_.handle(),
                            &requests.back()),
                  "MPI_Irecv");
        at += n;
      }
    }
    check_mpi(MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE),
              "MPI_Waitall");
    stats_.bytes_received += (raw - max_encoded_words(0, planes)) * sizeof(std::uint32_t);
    return into != nullptr;
  }

  // A dense chunk: its header on `tag`, then its planes from where they lie.
  void send_direct(std::span<const PixelSegment> pixels, std::size_t count, int planes, int to,
                   int tag) {
    const std::uint32_t sequence = next_sequence_[std::size_t(to)]++ % direct_span_;
    PooledBuffer header(pool_, kDirectHeaderWords + pixels.size());
    WordBuffer& h = header.words();
    h[0] = kDirectMarker;
    h[1] = std::uint32_t(count);
    h[2] = sequence;
    h[3] = std::uint32_t(planes);
    h[4] = std::uint32_t(pixels.size());
    for (std::size_t s = 0; s < pixels.size(); ++s) {
      h[kDirectHeaderWords + s] = std::uint32_t(pixels[s].count);
    }
    send(std::move(header), to, tag);
    for (int k = 0; k <= planes; ++k) {
      for (const PixelSegment& s : pixels) {
        const void* from = k == 0 ? static_cast<const void*>(s.pixels.depth)
                                  : s.pixels.payload + std::size_t(k - 1) * s.pixels.plane_stride;
        outbox_.emplace_back();
        sends_.emplace_back();
        check_mpi(MPI_Isend(from, as_count(s.count), MPI_UINT32_T, to, kDirectTag + int(sequence),
                            comm_.handle(), &sends_.back()),
                  "MPI_Isend");
        stats_.bytes_sent += s.count * sizeof(std::uint32_t);
      }
    }
  }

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
  std::size_t oldest_ = 0;                    // sends before it have completed
  std::vector<std::uint32_t> next_sequence_;  // of direct chunks, by destination
  std::uint32_t direct_span_ = 0;             // 0: no direct chunks
};

}  // namespace cinesched
