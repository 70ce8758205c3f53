#include "composite/swap_composite.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <numeric>
#include <utility>
#include <vector>

#include "composite/active_pixels.hpp"
#include "composite/buffer_pool.hpp"
#include "composite/exchange.hpp"
#include "composite/pixel_kernels.hpp"

namespace cinesched {
namespace {

constexpr int kFoldTag = 1;
constexpr int kRoundTag = 2;  // + round index
constexpr int kRedistributeTag = 1000;

using Range = std::pair<std::size_t, std::size_t>;

Range intersect(Range a, Range b) {
  const std::size_t lo = std::max(a.first, b.first);
  const std::size_t hi = std::min(a.second, b.second);
  return lo < hi ? Range{lo, hi} : Range{lo, lo};
}

std::size_t length(Range r) { return r.second - r.first; }

// Where each batch image sits in the one long range.
struct Layout {
  int planes = 0;
  std::vector<std::size_t> start;  // by batch index
  std::vector<int> order;          // batch indices in range order
  std::size_t total = 0;

  Range image_range(int i, std::span<const Image* const> locals) const {
    return {start[i], start[i] + locals[i]->pixels()};
  }
};

// Images go into the range slot by slot, each slot's member's rank taking its
// own images, so for n a multiple of the members and owners i mod P every
// final part is exactly its rank's images and nothing is redistributed.
Layout make_layout(const SwapSchedule& schedule, std::span<const Image* const> locals,
                   std::span<const int> owners) {
  Layout layout;
  layout.planes = locals.empty() ? 0 : locals.front()->planes();
  const int n = int(locals.size());
  std::vector<int> slot_of_rank(schedule.ranks(), schedule.members());
  for (int m = 0; m < schedule.members(); ++m) slot_of_rank[schedule.rank_of(m)] = schedule.slot(m);
  layout.order.resize(n);
  std::iota(layout.order.begin(), layout.order.end(), 0);
  std::stable_sort(layout.order.begin(), layout.order.end(),
                   [&](int a, int b) { return slot_of_rank[owners[a]] < slot_of_rank[owners[b]]; });
  layout.start.assign(n, 0);
  for (int i : layout.order) {
    layout.start[i] = layout.total;
    layout.total += locals[i]->pixels();
  }
  return layout;
}

// The composited pixels of one contiguous part of the range, in pieces of
// one chunk message's pixels: each piece is depth then the payload planes in
// one pool buffer (depth words are only ever read and written as float).
// Pieces, like messages, stay below the mmap threshold, and chunks received
// into a strip of the same range line up with its pieces.
class Strip {
 public:
  Strip() = default;
  Strip(Exchange& ex, Range range, int planes)
      : range_(range), step_(chunk_pixels(ex.chunk_words(), planes)) {
    for_each_chunk(ex.chunk_words(), range.first, range.second, planes,
                   [&](std::size_t a, std::size_t b) {
                     // Sized as a message of its pixels so that pieces and messages share
                     // the pool's buffers.
                     pieces_.emplace_back(ex.pool(), max_encoded_words(b - a, planes));
                   });
  }

  Range range() const { return range_; }

  /// Its pixels of `r`: where nothing was marked, background segments that
  /// are never read (every pixel of the strip is written, but only marked
  /// ones can be active).
  std::vector<PixelSegment> read(Range r) const {
    std::vector<PixelSegment> out;
    auto background = [&](std::size_t n) {
      if (n == 0) return;
      if (!out.empty() && out.back().pixels.depth == nullptr) {
        out.back().count += n;
      } else {
        out.push_back({{}, n});
      }
    };
    auto mark = std::lower_bound(marked_.begin(), marked_.end(), r.first,
                                 [](const Range& m, std::size_t at) { return m.second <= at; });
    for_each_piece(r, [&](std::size_t p, std::size_t off, std::size_t n) {
      const std::uint32_t* base = pieces_[p].words().data();
      const std::size_t len = piece_length(p);
      std::size_t at = range_.first + p * step_ + off;  // absolute position
      const std::size_t end = at + n;
      while (at < end) {
        while (mark != marked_.end() && mark->second <= at) ++mark;
        if (mark == marked_.end() || mark->first >= end) {
          background(end - at);
          break;
        }
        if (mark->first > at) {
          background(mark->first - at);
          at = mark->first;
        }
        const std::size_t stop = std::min(end, mark->second);
        const std::size_t o = at - (range_.first + p * step_);
        out.push_back({{reinterpret_cast<const float*>(base) + o, base + len + o, len}, stop - at});
        at = stop;
      }
    });
    return out;
  }

  /// Notes that [a, b) may hold active pixels: marks less than kMarkGap
  /// apart merge, since scanning a short background run costs less than a
  /// segment.
  void mark(std::size_t a, std::size_t b) {
    if (b <= a) return;
    auto it =
        std::lower_bound(marked_.begin(), marked_.end(), a,
                         [](const Range& m, std::size_t at) { return m.second + kMarkGap < at; });
    auto last = it;
    while (last != marked_.end() && last->first <= b + kMarkGap) {
      a = std::min(a, last->first);
      b = std::max(b, last->second);
      ++last;
    }
    it = marked_.erase(it, last);
    marked_.insert(it, Range{a, b});
  }
  /// Marks the segments of `src` that have pixels, the first at `at`.
  void mark(std::span<const PixelSegment> src, std::size_t at) {
    for (const PixelSegment& s : src) {
      if (s.pixels.depth != nullptr) mark(at, at + s.count);
      at += s.count;
    }
  }
  /// Marks the active runs of `message`, which covers pixels from `at` on.
  void mark(std::span<const std::uint32_t> message, std::size_t at) {
    for (const auto& [a, b] : active_runs(message, kMarkGap)) mark(at + a, at + b);
  }

  static constexpr std::size_t kMarkGap = 256;

  std::vector<PixelSegmentRef> write(Range r) {
    std::vector<PixelSegmentRef> out;
    for_each_piece(r, [&](std::size_t p, std::size_t off, std::size_t n) {
      std::uint32_t* base = pieces_[p].words().data();
      const std::size_t len = piece_length(p);
      out.push_back({{reinterpret_cast<float*>(base) + off, base + len + off, len}, n});
    });
    return out;
  }

 private:
  std::size_t piece_length(std::size_t p) const {
    return std::min(step_, range_.second - range_.first - p * step_);
  }

  // Calls fn(piece, offset in it, count) for each piece overlapping r (which
  // lies within range()), in order.
  template <class Fn>
  void for_each_piece(Range r, Fn fn) const {
    std::size_t pos = r.first;
    while (pos < r.second) {
      const std::size_t p = (pos - range_.first) / step_;
      const std::size_t off = pos - range_.first - p * step_;
      const std::size_t n = std::min(piece_length(p) - off, r.second - pos);
      fn(p, off, n);
      pos += n;
    }
  }

  Range range_{0, 0};
  std::size_t step_ = 1;
  std::vector<PooledBuffer> pieces_;
  std::vector<Range> marked_;  // sorted, apart: where active pixels may lie
};

// The batch as this rank sees it: inputs, owners and the images it returns,
// made on first use so that the last round can composite straight into them.
struct Batch {
  const Layout& layout;
  std::span<const Image* const> locals;
  std::span<const int> owners;
  int me;
  std::vector<Image> outputs;
  std::vector<bool> made;
  const std::function<Image(ImageType, int, int)>& new_image;

  Range image_range(int i) const { return layout.image_range(i, locals); }

  // Calls fn(i, piece) for each image overlapping r, in range order.
  template <class Fn>
  void for_each_image(Range r, Fn fn) const {
    for (int i : layout.order) {
      const Range piece = intersect(image_range(i), r);
      if (length(piece) > 0) fn(i, piece);
    }
  }

  bool owns_all(Range r) const {
    bool all = true;
    for_each_image(r, [&](int i, Range) { all = all && owners[i] == me; });
    return all;
  }

  Image& output(int i) {
    if (!made[i]) {
      outputs[i] = new_image(locals[i]->type(), locals[i]->width(), locals[i]->height());
      made[i] = true;
    }
    return outputs[i];
  }

  std::vector<PixelSegmentRef> output_segments(Range r) {
    std::vector<PixelSegmentRef> out;
    for_each_image(r, [&](int i, Range piece) {
      out.push_back({pixels_of(output(i), piece.first - layout.start[i]), length(piece)});
    });
    return out;
  }
};

// Pixels [first, first + count) of a sub-image, those outside the bands it
// was drawn in (Image::drawn()) as background segments that are never read:
// a rank's block covers a part of the frame, its silhouette a part of each
// row of it, and scanning the rest for active pixels read memory for nothing.
void append_local(std::vector<PixelSegment>& out, const Image& image, std::size_t first,
                  std::size_t count) {
  const std::size_t last = first + count;
  const std::size_t width = std::size_t(image.width());
  std::size_t at = first;              // pixels before it are appended
  const std::size_t own = out.size();  // segments before it are another image's
  auto pixels_to = [&](std::size_t a, std::size_t b) {
    a = std::clamp(a, at, last);
    b = std::clamp(b, a, last);
    if (b == a) return;
    if (a > at) out.push_back({{}, a - at});
    if (out.size() > own && out.back().pixels.depth != nullptr &&
        out.back().pixels.depth + out.back().count == image.depth().data() + a) {
      out.back().count += b - a;  // rows of a band as wide as the image
    } else {
      out.push_back({pixels_of(image, a), b - a});
    }
    at = b;
  };
  for (const PixelRect& band : image.drawn()) {
    const auto [band_first, band_last] = band.span(image.width());
    if (band_last <= first) continue;
    if (band_first >= last) break;
    // Only the band's rows that meet [first, last).
    const int y_first = std::max<int>(band.y0, int(first / width));
    const int y_last = std::min<int>(band.y1, int((last + width - 1) / width));
    for (int y = y_first; y < y_last; ++y) {
      pixels_to(std::size_t(y) * width + band.x0, std::size_t(y) * width + band.x1);
    }
  }
  if (last > at) out.push_back({{}, last - at});
}

// What this rank currently holds: its own sub-images (before any merge), a
// strip, or (after the last round) parts of its own output images. All are
// read as segments of the long range.
class Holding {
 public:
  explicit Holding(const Batch& batch) : batch_(batch), range_{0, batch.layout.total} {}

  Range range() const { return range_; }
  bool in_outputs() const { return state_ == State::outputs; }
  void take(Strip strip) {
    strip_ = std::move(strip);
    range_ = strip_.range();
    state_ = State::strip;
  }
  void take_outputs(Range r) {
    strip_ = Strip();
    range_ = r;
    state_ = State::outputs;
  }
  void drop() {
    strip_ = Strip();
    range_ = {range_.first, range_.first};
  }

  std::vector<PixelSegment> segments(Range r) const {
    std::vector<PixelSegment> out;
    if (length(r) == 0) return out;
    if (state_ == State::strip) return strip_.read(r);
    batch_.for_each_image(r, [&](int i, Range piece) {
      const std::size_t first = piece.first - batch_.layout.start[i];
      if (state_ == State::locals) {
        append_local(out, *batch_.locals[i], first, length(piece));
      } else {
        out.push_back({pixels_of(batch_.outputs[i], first), length(piece)});
      }
    });
    return out;
  }

 private:
  enum class State { locals, strip, outputs };
  const Batch& batch_;
  Range range_;
  Strip strip_;
  State state_ = State::locals;
};

// What Exchange::send_chunks asks for: the held pixels of a chunk.
auto segments_of(const Holding& holding) {
  return [&holding](std::size_t a, std::size_t b) { return holding.segments({a, b}); };
}

// Copies the concatenation of src into the concatenation of dst (same total).
void copy_into(std::span<const PixelSegment> src, std::span<const PixelSegmentRef> dst,
               int planes) {
  std::size_t d = 0;
  std::size_t d_off = 0;
  for (const PixelSegment& s : src) {
    std::size_t s_off = 0;
    while (s_off < s.count) {
      while (d_off == dst[d].count) {
        ++d;
        d_off = 0;
      }
      const std::size_t n = std::min(s.count - s_off, dst[d].count - d_off);
      const PixelsRef to{dst[d].pixels.depth + d_off, dst[d].pixels.payload + d_off,
                         dst[d].pixels.plane_stride};
      if (s.pixels.depth == nullptr) {
        fill_background(to, n, planes);
      } else {
        const PixelsCRef from{s.pixels.depth + s_off, s.pixels.payload + s_off,
                              s.pixels.plane_stride};
        copy_pixels(to, from, n, planes);
      }
      s_off += n;
      d_off += n;
    }
  }
}

// Composites `under` (its segments without pixels are background, which
// loses to every pixel) into `dst`, which holds as many pixels: the nearer
// fragment wins whichever side it is on (composite_into).
void composite_under(std::span<const PixelSegment> under, const PixelSegmentRef& dst, int planes) {
  std::size_t at = 0;
  for (const PixelSegment& u : under) {
    if (u.pixels.depth != nullptr) {
      const PixelsRef to{dst.pixels.depth + at, dst.pixels.payload + at, dst.pixels.plane_stride};
      composite_into(to, u.pixels, u.count, planes, false);
    }
    at += u.count;
  }
}

// Before round 0 a folding rank hands its whole range to the rank below,
// whose fragments therefore win ties.
void fold(Exchange& ex, const SwapSchedule& schedule, const Layout& layout, Holding& holding) {
  const int me = ex.comm().rank();
  const Range all = holding.range();
  if (const int into = schedule.folds_into(me); into >= 0) {
    ex.send_chunks(all.first, all.second, layout.planes, segments_of(holding), into, kFoldTag);
    ex.wait_sends();
    holding.drop();
    return;
  }
  const int from = schedule.folded_into_me(me);
  if (from < 0 || layout.total == 0) return;
  std::vector<ChunkArrival> inbox;
  std::vector<MPI_Request> requests;
  ex.receive_chunks(all.first, all.second, layout.planes, from, kFoldTag, inbox, requests);
  Strip strip(ex, all, layout.planes);
  const std::vector<PixelSegment> own = holding.segments(all);
  copy_into(own, strip.write(all), layout.planes);
  strip.mark(own, all.first);
  for (std::size_t done = 0; done < requests.size(); ++done) {
    ChunkArrival& in = inbox[ex.next_arrival(requests, inbox)];
    composite_active_pixels(in.buffer.words(), strip.write({in.first, in.last}), layout.planes,
                            false);
    strip.mark(in.buffer.words(), in.first);
    in.buffer = PooledBuffer();
  }
  holding.take(std::move(strip));
}

// One round: send every other part to its group member, keep part `digit`,
// and merge the arriving parts so that the merged members always form a
// contiguous run of digits; each arriving part then lies wholly below or
// wholly above it, which decides its ties.
void swap_round(Exchange& ex, const SwapSchedule& schedule, int member, int round, Batch& batch,
                Holding& holding) {
  const int planes = batch.layout.planes;
  const int k = schedule.k(round);
  const int d = schedule.digit(member, round);
  const Range current = holding.range();
  const Range mine = SwapSchedule::part(current.first, current.second, d, k);
  const int tag = kRoundTag + round;

  // Member j's part of `mine`, as chunks; `left` counts those not yet merged.
  struct Incoming {
    std::vector<ChunkArrival> chunks;
    std::vector<MPI_Request> requests;
    std::size_t left = 0;
  };
  std::vector<Incoming> inbox(k);
  if (length(mine) > 0) {
    for (int j = 0; j < k; ++j) {
      if (j == d) continue;
      ex.receive_chunks(mine.first, mine.second, planes,
                        schedule.rank_of(schedule.partner(member, round, j)), tag, inbox[j].chunks,
                        inbox[j].requests);
      inbox[j].left = inbox[j].chunks.size();
    }
  }
  // Start with the member after this one so that not everyone sends to
  // digit 0 first.
  for (int t = 1; t < k; ++t) {
    const int j = (d + t) % k;
    const Range part = SwapSchedule::part(current.first, current.second, j, k);
    if (length(part) == 0) continue;
    ex.send_chunks(part.first, part.second, planes, segments_of(holding),
                   schedule.rank_of(schedule.partner(member, round, j)), tag);
  }

  // A last part that lies wholly in this rank's own images is composited in
  // place there, saving a strip and a copy per pixel.
  const bool in_place = round == schedule.rounds() - 1 && length(mine) > 0 && batch.owns_all(mine);
  Strip strip;
  if (!in_place) strip = Strip(ex, mine, planes);
  auto dst = [&](Range r) { return in_place ? batch.output_segments(r) : strip.write(r); };
  // The first chunk to arrive for a piece of `mine` (every member's chunks
  // cut it alike) composites over the pixels this rank holds there, so they
  // are read once instead of being copied first; a piece no chunk reached
  // is copied at the end.
  std::vector<Range> pieces;
  if (length(mine) > 0) {
    for_each_chunk(ex.chunk_words(), mine.first, mine.second, planes,
                   [&](std::size_t a, std::size_t b) {
                     pieces.push_back({a, b});
                   });
  }
  std::vector<bool> filled(pieces.size(), false);
  // Chunks of the two members at the ends of the run merge in any order
  // (they cover different pixels, or lie on opposite sides of the run); a
  // member joins the run once all its chunks are in.
  int lo = d;
  int hi = d;
  std::vector<MPI_Request> ends;
  std::vector<std::pair<int, std::size_t>> which;  // (member digit, chunk) of ends[i]
  while (length(mine) > 0 && (lo > 0 || hi < k - 1)) {
    ends.clear();
    which.clear();
    for (const int j : {lo - 1, hi + 1}) {
      if (j < 0 || j >= k) continue;
      for (std::size_t c = 0; c < inbox[j].requests.size(); ++c) {
        if (inbox[j].requests[c] == MPI_REQUEST_NULL) continue;
        ends.push_back(inbox[j].requests[c]);
        which.emplace_back(j, c);
      }
    }
    int index = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(ends.size()), ends.data(), &index, &status), "MPI_Waitany");
    const auto [j, c] = which[index];
    Incoming& in = inbox[j];
    in.requests[c] = MPI_REQUEST_NULL;
    ChunkArrival& chunk = in.chunks[c];
    const Range piece{chunk.first, chunk.last};
    // A dense chunk that is the first to reach a piece of this rank's own
    // output is received straight into it, and this rank's pixels composite
    // into it there: no pass reads the chunk back from a buffer.
    std::vector<PixelSegmentRef> out;
    if (in_place && !filled[c]) out = dst(piece);
    const bool into_output = out.size() == 1
                                 ? ex.arrived_into(chunk.buffer, status, out.front(), planes)
                                 : (ex.arrived(chunk.buffer, status), false);
    if (into_output) {
      composite_under(holding.segments(piece), out.front(), planes);
      filled[c] = true;
    } else if (filled[c]) {
      composite_active_pixels(chunk.buffer.words(), dst(piece), planes, j < d);
    } else {
      const std::vector<PixelSegment> under = holding.segments(piece);
      composite_active_pixels_over(chunk.buffer.words(), under, dst(piece), planes, j < d);
      if (!in_place) strip.mark(under, piece.first);
      filled[c] = true;
    }
    if (!in_place) strip.mark(chunk.buffer.words(), piece.first);
    chunk.buffer = PooledBuffer();  // back to the pool for the next chunk or round
    if (--in.left == 0) {
      if (j < d) {
        --lo;
      } else {
        ++hi;
      }
    }
  }
  for (std::size_t c = 0; c < pieces.size(); ++c) {
    if (filled[c]) continue;
    const std::vector<PixelSegment> under = holding.segments(pieces[c]);
    copy_into(under, dst(pieces[c]), planes);
    if (!in_place) strip.mark(under, pieces[c].first);
  }
  ex.wait_sends();
  if (in_place) {
    holding.take_outputs(mine);
  } else {
    holding.take(std::move(strip));
  }
}

std::vector<Image> redistribute(Exchange& ex, const SwapSchedule& schedule, Batch& batch,
                                const Holding& holding) {
  const int me = batch.me;
  const int n = int(batch.locals.size());
  const int planes = batch.layout.planes;
  std::vector<ChunkArrival> incoming;
  std::vector<int> image_of;  // by chunk
  std::vector<MPI_Request> requests;
  for (int i = 0; i < n; ++i) {
    if (batch.owners[i] != me) continue;
    Image& out = batch.output(i);
    const Range image = batch.image_range(i);
    for (int m = 0; m < schedule.members(); ++m) {
      const Range piece = intersect(image, schedule.final_range(m, batch.layout.total));
      if (length(piece) == 0) continue;
      if (schedule.rank_of(m) == me) {
        if (holding.in_outputs()) continue;  // composited in place already
        const PixelSegmentRef dst{pixels_of(out, piece.first - image.first), length(piece)};
        copy_into(holding.segments(piece), {&dst, 1}, planes);
        continue;
      }
      ex.receive_chunks(piece.first, piece.second, planes, schedule.rank_of(m), kRedistributeTag,
                        incoming, requests);
      image_of.resize(incoming.size(), i);
    }
  }
  for (int i = 0; i < n; ++i) {
    if (batch.owners[i] == me) continue;
    const Range piece = intersect(batch.image_range(i), holding.range());
    if (length(piece) == 0) continue;
    ex.send_chunks(piece.first, piece.second, planes, segments_of(holding), batch.owners[i],
                   kRedistributeTag);
  }
  for (std::size_t done = 0; done < requests.size(); ++done) {
    int index = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(requests.size()), requests.data(), &index, &status), "MPI_Waitany");
    ChunkArrival& in = incoming[std::size_t(index)];
    const int i = image_of[std::size_t(index)];
    const PixelSegmentRef dst{pixels_of(batch.outputs[i], in.first - batch.image_range(i).first),
                              in.last - in.first};
    // Only this part reaches the owner there: a decode, whatever the image
    // held, or for a dense chunk a receive straight into the image.
    if (!ex.arrived_into(in.buffer, status, dst, planes)) {
      decode_active_pixels(in.buffer.words(), {&dst, 1}, planes);
    }
    in.buffer = PooledBuffer();
  }
  ex.wait_sends();
  std::vector<Image> owned;
  for (int i = 0; i < n; ++i) {
    if (batch.owners[i] == me) owned.push_back(std::move(batch.outputs[i]));
  }
  return owned;
}

}  // namespace

std::vector<Image> swap_composite(CompositeContext& context, const SwapSchedule& schedule,
                                  std::span<const Image* const> locals, std::span<const int> owners,
                                  CompositeStats& stats) {
  try {
    const Layout layout = make_layout(schedule, locals, owners);
    Batch batch{layout,
                locals,
                owners,
                context.comm().rank(),
                std::vector<Image>(locals.size()),
                std::vector<bool>(locals.size(), false),
                context.new_image};
    Holding holding(batch);
    Exchange ex(context, stats);
    fold(ex, schedule, layout, holding);
    const int member = schedule.member(context.comm().rank());
    if (member >= 0) {
      for (int round = 0; round < schedule.rounds(); ++round) {
        swap_round(ex, schedule, member, round, batch, holding);
      }
    }
    return redistribute(ex, schedule, batch, holding);
  } catch (const std::exception& e) {
    // Peers may be blocked on messages this rank will never send or receive.
    std::fprintf(stderr, "cinesched composite: rank %d failed: %s; aborting\n",
                 context.comm().rank(), e.what());
    context.comm().abort(3);
  }
}

}  // namespace cinesched
