#include "composite/swap_composite.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <numeric>

#include "composite/active_pixels.hpp"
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

PixelsCRef view(const Image& image, std::size_t offset) {
  return {image.depth().data() + offset,
          image.planes() > 0 ? image.plane(0).data() + offset : nullptr, image.pixels()};
}

PixelsRef view(Image& image, std::size_t offset) {
  return {image.depth().data() + offset,
          image.planes() > 0 ? image.plane(0).data() + offset : nullptr, image.pixels()};
}

// The composited pixels of one contiguous part of the range.
class Strip {
 public:
  Strip() = default;
  Strip(Range range, int planes)
      : range_(range), depth_(length(range)), payload_(length(range) * std::size_t(planes)) {}

  Range range() const { return range_; }
  PixelsRef at(std::size_t pos) {
    return {depth_.data() + (pos - range_.first), payload_.data() + (pos - range_.first),
            length(range_)};
  }
  PixelsCRef at(std::size_t pos) const {
    return {depth_.data() + (pos - range_.first), payload_.data() + (pos - range_.first),
            length(range_)};
  }
  PixelSegmentRef segment() { return {at(range_.first), length(range_)}; }

 private:
  Range range_{0, 0};
  std::vector<float, UninitAllocator<float>> depth_;
  std::vector<std::uint32_t, UninitAllocator<std::uint32_t>> payload_;
};

// What this rank currently holds: its own sub-images (before any merge) or a
// strip. Both are read as segments of the long range.
class Holding {
 public:
  Holding(const Layout& layout, std::span<const Image* const> locals)
      : layout_(layout), locals_(locals), range_{0, layout.total} {}

  Range range() const { return range_; }
  void take(Strip strip) {
    strip_ = std::move(strip);
    range_ = strip_.range();
    merged_ = true;
  }
  void drop() { range_ = {range_.first, range_.first}; }

  std::vector<PixelSegment> segments(Range r) const {
    std::vector<PixelSegment> out;
    if (length(r) == 0) return out;
    if (merged_) {
      out.push_back({strip_.at(r.first), length(r)});
      return out;
    }
    for (int i : layout_.order) {
      const Range piece = intersect(layout_.image_range(i, locals_), r);
      if (length(piece) == 0) continue;
      out.push_back({view(*locals_[i], piece.first - layout_.start[i]), length(piece)});
    }
    return out;
  }

 private:
  const Layout& layout_;
  std::span<const Image* const> locals_;
  Range range_;
  Strip strip_;
  bool merged_ = false;
};

void copy_segments(std::span<const PixelSegment> src, PixelsRef dst, int planes) {
  for (const PixelSegment& s : src) {
    copy_pixels(dst, s.pixels, s.count, planes);
    dst.depth += s.count;
    dst.payload += s.count;
  }
}

// Before round 0 a folding rank hands its whole range to the rank below,
// whose fragments therefore win ties.
void fold(Exchange& ex, const SwapSchedule& schedule, const Layout& layout, Holding& holding) {
  const int me = ex.comm().rank();
  if (const int into = schedule.folds_into(me); into >= 0) {
    WordBuffer message;
    encode_active_pixels(holding.segments(holding.range()), layout.planes, message);
    ex.send(std::move(message), into, kFoldTag);
    ex.wait_sends();
    holding.drop();
    return;
  }
  const int from = schedule.folded_into_me(me);
  if (from < 0 || layout.total == 0) return;
  WordBuffer inbox;
  MPI_Request request =
      ex.receive(inbox, max_encoded_words(layout.total, layout.planes), from, kFoldTag);
  Strip strip(holding.range(), layout.planes);
  copy_segments(holding.segments(holding.range()), strip.at(holding.range().first), layout.planes);
  MPI_Status status;
  check_mpi(MPI_Wait(&request, &status), "MPI_Wait");
  ex.arrived(inbox, status);
  const PixelSegmentRef dst = strip.segment();
  composite_active_pixels(inbox, {&dst, 1}, layout.planes, false);
  holding.take(std::move(strip));
}

// One round: send every other part to its group member, keep part `digit`,
// and merge the arriving parts so that the merged members always form a
// contiguous run of digits; each arriving part then lies wholly below or
// wholly above it, which decides its ties.
void swap_round(Exchange& ex, const SwapSchedule& schedule, int member, int round,
                const Layout& layout, Holding& holding) {
  const int k = schedule.k(round);
  const int d = schedule.digit(member, round);
  const Range current = holding.range();
  const Range mine = SwapSchedule::part(current.first, current.second, d, k);
  const int tag = kRoundTag + round;

  std::vector<WordBuffer> inbox(k);
  std::vector<MPI_Request> pending(k, MPI_REQUEST_NULL);
  if (length(mine) > 0) {
    for (int j = 0; j < k; ++j) {
      if (j == d) continue;
      pending[j] = ex.receive(inbox[j], max_encoded_words(length(mine), layout.planes),
                              schedule.rank_of(schedule.partner(member, round, j)), tag);
    }
  }
  // Start with the member after this one so that not everyone sends to
  // digit 0 first.
  for (int t = 1; t < k; ++t) {
    const int j = (d + t) % k;
    const Range part = SwapSchedule::part(current.first, current.second, j, k);
    if (length(part) == 0) continue;
    WordBuffer message;
    encode_active_pixels(holding.segments(part), layout.planes, message);
    ex.send(std::move(message), schedule.rank_of(schedule.partner(member, round, j)), tag);
  }

  Strip strip(mine, layout.planes);
  copy_segments(holding.segments(mine), strip.at(mine.first), layout.planes);
  const PixelSegmentRef dst = strip.segment();
  int lo = d;
  int hi = d;
  while (length(mine) > 0 && (lo > 0 || hi < k - 1)) {
    MPI_Request ends[2] = {lo > 0 ? pending[lo - 1] : MPI_REQUEST_NULL,
                           hi < k - 1 ? pending[hi + 1] : MPI_REQUEST_NULL};
    int index = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(2, ends, &index, &status), "MPI_Waitany");
    const int j = index == 0 ? lo - 1 : hi + 1;
    pending[j] = MPI_REQUEST_NULL;
    ex.arrived(inbox[j], status);
    composite_active_pixels(inbox[j], {&dst, 1}, layout.planes, j < d);
    WordBuffer().swap(inbox[j]);
    if (index == 0) {
      --lo;
    } else {
      ++hi;
    }
  }
  ex.wait_sends();
  holding.take(std::move(strip));
}

std::vector<Image> redistribute(Exchange& ex, const SwapSchedule& schedule, const Layout& layout,
                                std::span<const Image* const> locals, std::span<const int> owners,
                                const Holding& holding) {
  const int me = ex.comm().rank();
  const int n = int(locals.size());
  struct Incoming {
    int image;
    Range range;
    WordBuffer buffer;
  };
  std::vector<Image> result(n);
  std::vector<Incoming> incoming;
  std::vector<MPI_Request> requests;
  incoming.reserve(std::size_t(n) * schedule.members());
  for (int i = 0; i < n; ++i) {
    if (owners[i] != me) continue;
    result[i] = Image(locals[i]->type(), locals[i]->width(), locals[i]->height());
    const Range image = layout.image_range(i, locals);
    for (int m = 0; m < schedule.members(); ++m) {
      const Range piece = intersect(image, schedule.final_range(m, layout.total));
      if (length(piece) == 0) continue;
      if (schedule.rank_of(m) == me) {
        copy_segments(holding.segments(piece), view(result[i], piece.first - image.first),
                      layout.planes);
        continue;
      }
      incoming.push_back({i, piece, {}});
      requests.push_back(ex.receive(incoming.back().buffer,
                                    max_encoded_words(length(piece), layout.planes),
                                    schedule.rank_of(m), kRedistributeTag));
    }
  }
  for (int i = 0; i < n; ++i) {
    if (owners[i] == me) continue;
    const Range piece = intersect(layout.image_range(i, locals), holding.range());
    if (length(piece) == 0) continue;
    WordBuffer message;
    encode_active_pixels(holding.segments(piece), layout.planes, message);
    ex.send(std::move(message), owners[i], kRedistributeTag);
  }
  for (std::size_t done = 0; done < requests.size(); ++done) {
    int index = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(requests.size()), requests.data(), &index, &status), "MPI_Waitany");
    Incoming& in = incoming[index];
    ex.arrived(in.buffer, status);
    const Range image = layout.image_range(in.image, locals);
    const PixelSegmentRef dst{view(result[in.image], in.range.first - image.first),
                              length(in.range)};
    // The owner's image is background there, so every active pixel lands.
    composite_active_pixels(in.buffer, {&dst, 1}, layout.planes, true);
    WordBuffer().swap(in.buffer);
  }
  ex.wait_sends();
  std::vector<Image> owned;
  for (int i = 0; i < n; ++i) {
    if (owners[i] == me) owned.push_back(std::move(result[i]));
  }
  return owned;
}

}  // namespace

std::vector<Image> swap_composite(const Comm& comm, const SwapSchedule& schedule,
                                  std::span<const Image* const> locals, std::span<const int> owners,
                                  CompositeStats& stats) {
  try {
    const Layout layout = make_layout(schedule, locals, owners);
    Holding holding(layout, locals);
    Exchange ex(comm, stats);
    fold(ex, schedule, layout, holding);
    const int member = schedule.member(comm.rank());
    if (member >= 0) {
      for (int round = 0; round < schedule.rounds(); ++round) {
        swap_round(ex, schedule, member, round, layout, holding);
      }
    }
    return redistribute(ex, schedule, layout, locals, owners, holding);
  } catch (const std::exception& e) {
    // Peers may be blocked on messages this rank will never send or receive.
    std::fprintf(stderr, "cinesched composite: rank %d failed: %s; aborting\n", comm.rank(),
                 e.what());
    comm.abort(3);
  }
}

}  // namespace cinesched
