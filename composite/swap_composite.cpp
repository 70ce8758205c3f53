#include "composite/swap_composite.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <numeric>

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

PixelsCRef view(const Image& image, std::size_t offset) {
  return {image.depth().data() + offset,
          image.planes() > 0 ? image.plane(0).data() + offset : nullptr, image.pixels()};
}

PixelsRef view(Image& image, std::size_t offset) {
  return {image.depth().data() + offset,
          image.planes() > 0 ? image.plane(0).data() + offset : nullptr, image.pixels()};
}

// The composited pixels of one contiguous part of the range: depth then the
// payload planes in one pool buffer (depth words are only ever read and
// written as float).
class Strip {
 public:
  Strip() = default;
  Strip(Range range, int planes)
      : range_(range), storage_(length(range) * std::size_t(1 + planes)) {}

  Range range() const { return range_; }
  PixelsRef at(std::size_t pos) {
    std::uint32_t* base = storage_.words().data();
    const std::size_t off = pos - range_.first;
    return {reinterpret_cast<float*>(base) + off, base + length(range_) + off, length(range_)};
  }
  PixelsCRef at(std::size_t pos) const {
    const std::uint32_t* base = storage_.words().data();
    const std::size_t off = pos - range_.first;
    return {reinterpret_cast<const float*>(base) + off, base + length(range_) + off,
            length(range_)};
  }
  PixelSegmentRef segment() { return {at(range_.first), length(range_)}; }

 private:
  Range range_{0, 0};
  PooledBuffer storage_;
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
      outputs[i] = Image(locals[i]->type(), locals[i]->width(), locals[i]->height());
      made[i] = true;
    }
    return outputs[i];
  }

  std::vector<PixelSegmentRef> output_segments(Range r) {
    std::vector<PixelSegmentRef> out;
    for_each_image(r, [&](int i, Range piece) {
      out.push_back({view(output(i), piece.first - layout.start[i]), length(piece)});
    });
    return out;
  }
};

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
    if (state_ == State::strip) {
      out.push_back({strip_.at(r.first), length(r)});
      return out;
    }
    batch_.for_each_image(r, [&](int i, Range piece) {
      const Image& image = state_ == State::locals ? *batch_.locals[i] : batch_.outputs[i];
      out.push_back({view(image, piece.first - batch_.layout.start[i]), length(piece)});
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
      const PixelsCRef from{s.pixels.depth + s_off, s.pixels.payload + s_off,
                            s.pixels.plane_stride};
      copy_pixels(to, from, n, planes);
      s_off += n;
      d_off += n;
    }
  }
}

// Before round 0 a folding rank hands its whole range to the rank below,
// whose fragments therefore win ties.
void fold(Exchange& ex, const SwapSchedule& schedule, const Layout& layout, Holding& holding) {
  const int me = ex.comm().rank();
  if (const int into = schedule.folds_into(me); into >= 0) {
    ex.send(encode_pooled(holding.segments(holding.range()), layout.planes), into, kFoldTag);
    ex.wait_sends();
    holding.drop();
    return;
  }
  const int from = schedule.folded_into_me(me);
  if (from < 0 || layout.total == 0) return;
  PooledBuffer inbox;
  MPI_Request request =
      ex.receive(inbox, max_encoded_words(layout.total, layout.planes), from, kFoldTag);
  Strip strip(holding.range(), layout.planes);
  const PixelSegmentRef dst = strip.segment();
  copy_into(holding.segments(holding.range()), {&dst, 1}, layout.planes);
  MPI_Status status;
  check_mpi(MPI_Wait(&request, &status), "MPI_Wait");
  ex.arrived(inbox, status);
  composite_active_pixels(inbox.words(), {&dst, 1}, layout.planes, false);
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

  std::vector<PooledBuffer> inbox(k);
  std::vector<MPI_Request> pending(k, MPI_REQUEST_NULL);
  if (length(mine) > 0) {
    for (int j = 0; j < k; ++j) {
      if (j == d) continue;
      pending[j] = ex.receive(inbox[j], max_encoded_words(length(mine), planes),
                              schedule.rank_of(schedule.partner(member, round, j)), tag);
    }
  }
  // Start with the member after this one so that not everyone sends to
  // digit 0 first.
  for (int t = 1; t < k; ++t) {
    const int j = (d + t) % k;
    const Range part = SwapSchedule::part(current.first, current.second, j, k);
    if (length(part) == 0) continue;
    ex.send(encode_pooled(holding.segments(part), planes),
            schedule.rank_of(schedule.partner(member, round, j)), tag);
  }

  // A last part that lies wholly in this rank's own images is composited in
  // place there, saving a strip and a copy per pixel.
  const bool in_place = round == schedule.rounds() - 1 && length(mine) > 0 && batch.owns_all(mine);
  Strip strip;
  std::vector<PixelSegmentRef> dst;
  if (in_place) {
    dst = batch.output_segments(mine);
  } else {
    strip = Strip(mine, planes);
    dst.push_back(strip.segment());
  }
  copy_into(holding.segments(mine), dst, planes);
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
    composite_active_pixels(inbox[j].words(), dst, planes, j < d);
    inbox[j] = PooledBuffer();  // back to the pool for the next round
    if (index == 0) {
      --lo;
    } else {
      ++hi;
    }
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
  struct Incoming {
    int image;
    Range range;
    PooledBuffer buffer;
  };
  std::vector<Incoming> incoming;
  std::vector<MPI_Request> requests;
  incoming.reserve(std::size_t(n) * schedule.members());
  for (int i = 0; i < n; ++i) {
    if (batch.owners[i] != me) continue;
    Image& out = batch.output(i);
    const Range image = batch.image_range(i);
    for (int m = 0; m < schedule.members(); ++m) {
      const Range piece = intersect(image, schedule.final_range(m, batch.layout.total));
      if (length(piece) == 0) continue;
      if (schedule.rank_of(m) == me) {
        if (holding.in_outputs()) continue;  // composited in place already
        const PixelSegmentRef dst{view(out, piece.first - image.first), length(piece)};
        copy_into(holding.segments(piece), {&dst, 1}, planes);
        continue;
      }
      incoming.push_back({i, piece, {}});
      requests.push_back(ex.receive(incoming.back().buffer,
                                    max_encoded_words(length(piece), planes), schedule.rank_of(m),
                                    kRedistributeTag));
    }
  }
  for (int i = 0; i < n; ++i) {
    if (batch.owners[i] == me) continue;
    const Range piece = intersect(batch.image_range(i), holding.range());
    if (length(piece) == 0) continue;
    ex.send(encode_pooled(holding.segments(piece), planes), batch.owners[i], kRedistributeTag);
  }
  for (std::size_t done = 0; done < requests.size(); ++done) {
    int index = MPI_UNDEFINED;
    MPI_Status status;
    check_mpi(MPI_Waitany(int(requests.size()), requests.data(), &index, &status), "MPI_Waitany");
    Incoming& in = incoming[index];
    ex.arrived(in.buffer, status);
    const Range image = batch.image_range(in.image);
    const PixelSegmentRef dst{view(batch.outputs[in.image], in.range.first - image.first),
                              length(in.range)};
    // The owner's image is background there, so every active pixel lands.
    composite_active_pixels(in.buffer.words(), {&dst, 1}, planes, true);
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

std::vector<Image> swap_composite(const Comm& comm, const SwapSchedule& schedule,
                                  std::span<const Image* const> locals, std::span<const int> owners,
                                  CompositeStats& stats) {
  try {
    const Layout layout = make_layout(schedule, locals, owners);
    Batch batch{layout,
                locals,
                owners,
                comm.rank(),
                std::vector<Image>(locals.size()),
                std::vector<bool>(locals.size(), false)};
    Holding holding(batch);
    Exchange ex(comm, stats);
    fold(ex, schedule, layout, holding);
    const int member = schedule.member(comm.rank());
    if (member >= 0) {
      for (int round = 0; round < schedule.rounds(); ++round) {
        swap_round(ex, schedule, member, round, batch, holding);
      }
    }
    return redistribute(ex, schedule, batch, holding);
  } catch (const std::exception& e) {
    // Peers may be blocked on messages this rank will never send or receive.
    std::fprintf(stderr, "cinesched composite: rank %d failed: %s; aborting\n", comm.rank(),
                 e.what());
    comm.abort(3);
  }
}

}  // namespace cinesched
