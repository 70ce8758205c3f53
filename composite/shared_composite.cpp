#include "composite/shared_composite.hpp"

#include <mpi.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>

#include "composite/pixel_kernels.hpp"
#include "composite/shared_arena.hpp"
#include "runtime/error.hpp"

namespace cinesched {
namespace {

constexpr std::uint64_t kNowhere = ~std::uint64_t(0);

// An in-place composite's rows are shared out in claims of about this many
// pixels (a fetch_add on the node's counter each: well under 1 % of
// compositing them), and of at least kClaimsPerRank claims per rank, so that
// a batch of small images balances too.
constexpr std::size_t kClaimPixels = std::size_t(16) << 10;
constexpr std::size_t kClaimsPerRank = 4;

// Where one rank's sub-image of a batch image lies and how many bands it was
// drawn in; on the owner also where its output lies and how many bands
// outside which that output's pixels are background already
// (Image::drawn()). The bands themselves follow a rank's entries in its
// record, only as many as are used: `first` is the first's index there.
struct Entry {
  std::uint64_t input = kNowhere;
  std::uint64_t output = kNowhere;
  std::uint32_t bands = 0;
  std::uint32_t output_bands = 0;
  std::uint32_t first = 0;
  std::uint32_t unused = 0;
};
// A record is PixelRect-sized units: its entries, then the bands.
constexpr std::size_t kEntryUnits = sizeof(Entry) / sizeof(PixelRect);
static_assert(sizeof(Entry) == kEntryUnits * sizeof(PixelRect));

// One rank's entry of one image with its bands, as received.
struct Placed {
  std::uint64_t input = kNowhere;
  std::uint64_t output = kNowhere;
  std::span<const PixelRect> drawn;
  std::span<const PixelRect> output_drawn;
};

// Why a rank cannot take the shared path, as a bit each.
enum Refusal : std::uint32_t { kOutsideArena = 1, kNoRoom = 2 };

// Bands of rows in row order, walked row by row: the columns of the band
// holding each row, or none.
class BandCursor {
 public:
  BandCursor() = default;
  explicit BandCursor(std::span<const PixelRect> bands) : bands_(bands) {}
  // [x0, x1) of row y (rows asked in increasing order); empty if none.
  std::pair<int, int> columns(int y) {
    while (next_ < bands_.size() && bands_[next_].y1 <= y) ++next_;
    if (next_ < bands_.size() && bands_[next_].y0 <= y) return {bands_[next_].x0, bands_[next_].x1};
    return {0, 0};
  }

 private:
  std::span<const PixelRect> bands_;
  std::size_t next_ = 0;
};

// One rank's sub-image of the image being composited, as seen from here.
struct Source {
  PixelsCRef pixels;
  BandCursor bands;
};

// Composites rows of one image from every rank's sub-image into `out` (that
// image's pixels on its owner), asked in increasing order (the cursors only
// go forward). Per row it writes the columns from the leftmost to the
// rightmost edge of the sources' bands and of the output's own (`prior`,
// outside which it is background already), each once: columns no source
// covers as background, columns one covers as a copy, the rest as the
// nearest fragment of the sources covering them.
class RowCompositor {
 public:
  RowCompositor(std::vector<Source> sources, BandCursor prior, std::size_t width, PixelsRef out,
                int planes)
      : sources_(std::move(sources)), prior_(prior), width_(width), out_(out), planes_(planes) {
    columns_.resize(sources_.size());
    cuts_.reserve(2 * sources_.size() + 2);
    covering_.reserve(sources_.size());
  }
  void rows(int y0, int y1) {
    for (int y = y0; y < y1; ++y) row(y);
  }

 private:
  void row(int y) {
    const std::size_t ranks = sources_.size();
    cuts_.clear();
    if (const auto [a, b] = prior_.columns(y); a < b) cuts_.insert(cuts_.end(), {a, b});
    for (std::size_t q = 0; q < ranks; ++q) {
      columns_[q] = sources_[q].bands.columns(y);
      if (columns_[q].first < columns_[q].second) {
        cuts_.insert(cuts_.end(), {columns_[q].first, columns_[q].second});
      }
    }
    std::sort(cuts_.begin(), cuts_.end());
    cuts_.erase(std::unique(cuts_.begin(), cuts_.end()), cuts_.end());
    const std::size_t at_row = std::size_t(y) * width_;
    for (std::size_t c = 0; c + 1 < cuts_.size(); ++c) {
      const int a = cuts_[c], b = cuts_[c + 1];
      const std::size_t at = at_row + std::size_t(a), n = std::size_t(b - a);
      covering_.clear();
      for (std::size_t q = 0; q < ranks; ++q) {
        if (columns_[q].first <= a && b <= columns_[q].second) covering_.push_back(q);
      }
      const PixelsRef dst{out_.depth + at, out_.payload + at, out_.plane_stride};
      auto from = [&](std::size_t q) {
        const PixelsCRef& p = sources_[q].pixels;
        return PixelsCRef{p.depth + at, p.payload + at, p.plane_stride};
      };
      if (covering_.empty()) {
        fill_background(dst, n, planes_);
      } else if (covering_.size() == 1) {
        copy_pixels(dst, from(covering_[0]), n, planes_);
      } else {
        composite_over(dst, from(covering_[0]), from(covering_[1]), n, planes_, false);
        for (std::size_t k = 2; k < covering_.size(); ++k) {
          composite_into(dst, from(covering_[k]), n, planes_, false);
        }
      }
    }
  }

  std::vector<Source> sources_;
  BandCursor prior_;
  std::size_t width_;
  PixelsRef out_;
  int planes_;
  std::vector<int> cuts_;
  std::vector<std::pair<int, int>> columns_;  // this row's [x0, x1) by rank
  std::vector<std::size_t> covering_;
};

// What an output holds after its composite: background outside the bands
// of the union of every source's columns, row by row.
void narrow_output(Image& out, std::vector<BandCursor> sources) {
  const int h = out.height();
  std::vector<int> x0(std::size_t(h), 0), x1(std::size_t(h), 0);
  PixelRect box{out.width(), h, 0, 0};
  for (int y = 0; y < h; ++y) {
    int lo = out.width(), hi = 0;
    for (BandCursor& s : sources) {
      const auto [a, b] = s.columns(y);
      if (a >= b) continue;
      lo = std::min(lo, a);
      hi = std::max(hi, b);
    }
    if (lo >= hi) continue;
    x0[std::size_t(y)] = lo;
    x1[std::size_t(y)] = hi;
    box = {std::min(box.x0, lo), std::min(box.y0, y), std::max(box.x1, hi), y + 1};
  }
  if (box.empty()) box = {};
  out.background_outside(box, bands_of_rows(x0, x1));
}

PixelsCRef pixels_at(const std::byte* block, const Image& shape) {
  const auto* depth = reinterpret_cast<const float*>(block);
  const auto* payload = reinterpret_cast<const std::uint32_t*>(block + shape.pixels() * 4);
  return {depth, payload, shape.pixels()};
}

}  // namespace

std::optional<std::vector<Image>> shared_composite(CompositeContext& context,
                                                   std::span<const Image* const> locals,
                                                   std::span<const int> owners,
                                                   const CompositeOptions& options,
                                                   CompositeStats& stats) {
  const bool forced = options.transport == CompositeTransport::shared;
  SharedArena* arena = context.shared_arena();
  if (options.transport == CompositeTransport::messages) return std::nullopt;
  // Whether a context has an arena is the same on every rank (it is made
  // collectively), so this needs no agreement.
  if (arena == nullptr) {
    if (!forced) return std::nullopt;
    throw CollectiveError(
        "multi_composite: transport 'shared' needs a node-shared arena "
        "(CompositeContext::share_node_memory) on ranks that share one node");
  }
  const Comm& comm = context.comm();
  const int me = comm.rank();
  const int ranks = comm.size();
  const std::size_t n = locals.size();
  std::vector<std::optional<Image>> outputs(n);
  std::vector<Entry> mine(n);
  std::vector<PixelRect> bands;  // every entry's, in image order
  std::uint32_t refused = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Image& local = *locals[i];
    if (const auto at = arena->offset_of(local)) {
      mine[i].input = *at;
    } else {
      refused |= kOutsideArena;
    }
    const std::span<const PixelRect> drawn = local.drawn();
    mine[i].first = std::uint32_t(bands.size());
    mine[i].bands = std::uint32_t(drawn.size());
    bands.insert(bands.end(), drawn.begin(), drawn.end());
    if (owners[i] != me || refused != 0) continue;
    outputs[i] = context.new_shared_image
                     ? context.new_shared_image(local.type(), local.width(), local.height())
                     : arena->try_take(local.type(), local.width(), local.height());
    const std::optional<std::size_t> at = outputs[i] ? arena->offset_of(*outputs[i]) : std::nullopt;
    if (!at) {
      refused |= kNoRoom;
    } else {
      mine[i].output = *at;
      const std::span<const PixelRect> prior = outputs[i]->drawn();
      mine[i].output_bands = std::uint32_t(prior.size());
      bands.insert(bands.end(), prior.begin(), prior.end());
    }
  }
  // This rank's record: its entries, then only the bands they use.
  std::vector<PixelRect> send(kEntryUnits * n + bands.size());
  if (n > 0) std::memcpy(static_cast<void*>(send.data()), mine.data(), n * sizeof(Entry));
  std::copy(bands.begin(), bands.end(), send.begin() + std::ptrdiff_t(kEntryUnits * n));
  // How the rows will be shared out (see the claims below): the counter's
  // value now, which no rank moves until every rank has read it (no rank
  // claims before the allgathers, which every rank enters after reading it,
  // and every claim of the last composite came before its barrier), and rows
  // per claim, both the same on every rank, checked with the records.
  const std::uint64_t base = arena->claims().load(std::memory_order_acquire);
  std::size_t total = 0, widest = 1;
  for (const Image* image : locals) {
    total += std::size_t(image->height());
    widest = std::max(widest, std::size_t(image->width()));
  }
  const std::size_t per_claim = std::max<std::size_t>(
      1, std::min(kClaimPixels / widest, total / (kClaimsPerRank * std::size_t(ranks))));
  const std::uint64_t claims = (total + per_claim - 1) / per_claim;
  // First every rank's refusals, record length and claim plan, then the records.
  constexpr std::size_t kHeader = 4;
  const std::uint64_t header[kHeader] = {refused, send.size(), base, per_claim};
  std::vector<std::uint64_t> headers(kHeader * static_cast<std::size_t>(ranks));
  // The sub-images' pixels were written before this call: seen by every
  // rank after the allgathers (which order it) and the syncs around them.
  check_mpi(MPI_Win_sync(arena->window()), "MPI_Win_sync");
  check_mpi(MPI_Allgather(header, int(kHeader), MPI_UINT64_T, headers.data(), int(kHeader),
                          MPI_UINT64_T, comm.handle()),
            "MPI_Allgather");
  std::uint64_t any = 0;
  const auto peer_count = static_cast<std::size_t>(ranks);
  std::vector<int> counts(peer_count), displacements(peer_count);
  std::vector<std::size_t> start(peer_count);  // rank r's record in `all`, in units
  std::size_t units = 0;
  bool planned_alike = true;
  for (int r = 0; r < ranks; ++r) {
    const std::uint64_t* h = headers.data() + kHeader * std::size_t(r);
    any |= h[0];
    planned_alike = planned_alike && h[2] == base && h[3] == per_claim;
    const std::size_t length = std::size_t(h[1]);
    start[std::size_t(r)] = units;
    counts[std::size_t(r)] = int(length * sizeof(PixelRect));
    displacements[std::size_t(r)] = int(units * sizeof(PixelRect));
    units += length;
  }
  // Every rank sees every header, so all throw together: a rank that found
  // the counter elsewhere would composite rows twice or leave some undone.
  if (!planned_alike) {
    throw std::logic_error("multi_composite: the ranks read the in-place claim counter apart");
  }
  if (any != 0) {
    if (!forced) return std::nullopt;  // outputs taken here go back to the arena
    throw CollectiveError(std::string("multi_composite: transport 'shared' is not possible: ") +
                          ((any & kOutsideArena) != 0
                               ? "an input image does not lie in the context's arena"
                               : "an owner's arena segment has no room for its outputs"));
  }
  std::vector<PixelRect> all(units);
  check_mpi(MPI_Allgatherv(send.data(), int(send.size() * sizeof(PixelRect)), MPI_BYTE, all.data(),
                           counts.data(), displacements.data(), MPI_BYTE, comm.handle()),
            "MPI_Allgatherv");
  check_mpi(MPI_Win_sync(arena->window()), "MPI_Win_sync");
  auto placed = [&](int rank, std::size_t i) {
    const PixelRect* record = all.data() + start[std::size_t(rank)];
    Entry e;
    std::memcpy(static_cast<void*>(&e), record + kEntryUnits * i, sizeof e);
    const PixelRect* drawn = record + kEntryUnits * n + e.first;
    return Placed{e.input, e.output, {drawn, e.bands}, {drawn + e.bands, e.output_bands}};
  };

  // The batch is one long run of rows (every image's, in batch order) cut
  // into `claims` runs of `per_claim` rows (the last one shorter). Each rank
  // claims the next run with one fetch_add on the node's counter, composites
  // it and claims again until the runs are gone (each rank's last claim
  // overshoots by one): a rank that is slower, or off its core, simply
  // claims fewer. Claim c is the counter's value base + c, so each run is
  // claimed by exactly one rank. Memory order: a claim publishes nothing and
  // reads nothing another rank wrote in this composite, only the counter,
  // whose read-modify-writes are atomic whatever their order, so relaxed
  // suffices for them; the pixels are ordered by the MPI_Win_sync and the
  // collectives around the composite (the sub-images seen before any claim,
  // every share in its owner's image after synchronise()). A rank's claims
  // come in increasing order, so the images (and their bands) are walked
  // forward once.
  if (arena->before_claiming) arena->before_claiming();
  const std::atomic_ref<std::uint64_t> counter = arena->claims();
  std::vector<Source> sources(static_cast<std::size_t>(ranks));
  std::optional<RowCompositor> image_rows;
  std::size_t at = 0, row0 = 0;  // image `at` starts at row0 of the long run
  std::size_t prepared = n;      // the image image_rows composites
  for (;;) {
    const std::uint64_t claim = counter.fetch_add(1, std::memory_order_relaxed) - base;
    if (claim >= claims) break;
    std::size_t a = std::size_t(claim) * per_claim;
    const std::size_t b = std::min(total, a + per_claim);
    stats.in_place_rows += b - a;
    while (a < b) {
      while (row0 + std::size_t(locals[at]->height()) <= a) {
        row0 += std::size_t(locals[at++]->height());
      }
      const Image& shape = *locals[at];
      if (prepared != at) {
        for (int r = 0; r < ranks; ++r) {
          const Placed p = placed(r, at);
          sources[std::size_t(r)] = {pixels_at(arena->segment(r) + p.input, shape),
                                     BandCursor(p.drawn)};
        }
        const Placed owner = placed(owners[at], at);
        const PixelsCRef out = pixels_at(arena->segment(owners[at]) + owner.output, shape);
        image_rows.emplace(sources, BandCursor(owner.output_drawn), std::size_t(shape.width()),
                           PixelsRef{const_cast<float*>(out.depth),
                                     const_cast<std::uint32_t*>(out.payload), out.plane_stride},
                           shape.planes());
        prepared = at;
      }
      const std::size_t e = std::min(b, row0 + std::size_t(shape.height()));
      image_rows->rows(int(a - row0), int(e - row0));
      a = e;
    }
  }
  // Every share is in its owner's image, and nobody reads a sub-image now.
  arena->synchronise();
  std::vector<Image> owned;
  for (std::size_t i = 0; i < n; ++i) {
    if (!outputs[i]) continue;
    std::vector<BandCursor> drawn;
    for (int r = 0; r < ranks; ++r) {
      drawn.emplace_back(placed(r, i).drawn);
    }
    narrow_output(*outputs[i], drawn);
    owned.push_back(std::move(*outputs[i]));
  }
  return owned;
}

std::optional<std::vector<Image>> shared_gather(CompositeContext& context,
                                                std::span<const Image* const> owned,
                                                std::span<const int> owners, int root) {
  SharedArena* arena = context.shared_arena();
  if (arena == nullptr) return std::nullopt;
  const Comm& comm = context.comm();
  const int me = comm.rank();
  const std::size_t n = owners.size();
  // Per image, its owner's entry: offset in the owner's segment, type, width, height.
  struct Entry {
    std::uint64_t offset = kNowhere;
    std::uint32_t type = 0, width = 0, height = 0, refused = 0;
  };
  std::vector<Entry> mine(n), all(n * std::size_t(comm.size()));
  std::size_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (owners[i] != me) continue;
    const Image& image = *owned[next++];
    const std::optional<std::size_t> at = arena->offset_of(image);
    mine[i] = {at ? *at : kNowhere, std::uint32_t(image.type()), std::uint32_t(image.width()),
               std::uint32_t(image.height()), at ? 0u : 1u};
  }
  check_mpi(MPI_Win_sync(arena->window()), "MPI_Win_sync");
  check_mpi(MPI_Allgather(mine.data(), int(n * sizeof(Entry)), MPI_BYTE, all.data(),
                          int(n * sizeof(Entry)), MPI_BYTE, comm.handle()),
            "MPI_Allgather");
  check_mpi(MPI_Win_sync(arena->window()), "MPI_Win_sync");
  for (std::size_t i = 0; i < n; ++i) {
    if (all[std::size_t(owners[i]) * n + i].refused != 0) return std::nullopt;
  }
  std::vector<Image> result;
  if (me == root) {
    result.resize(n);
    next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (owners[i] == me) {
        result[i] = *owned[next++];  // the caller keeps its images
        continue;
      }
      const Entry& e = all[std::size_t(owners[i]) * n + i];
      const ImageType type = static_cast<ImageType>(e.type);
      result[i] = context.new_image(type, int(e.width), int(e.height));
      const PixelsCRef from = pixels_at(arena->segment(owners[i]) + e.offset, result[i]);
      copy_pixels(pixels_of(result[i]), from, result[i].pixels(), result[i].planes());
    }
  }
  // Root has read every owner's images: they may go.
  arena->synchronise();
  return result;
}

}  // namespace cinesched
