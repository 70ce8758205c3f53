// Compositing tests: every algorithm of the registry, both image types, odd
// rank counts and batches, against a reference computed locally from every
// rank's sub-image (each rank regenerates all of them from the seed).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "composite/active_pixels.hpp"
#include "composite/buffer_pool.hpp"
#include "composite/compositor.hpp"
#include "composite/exchange.hpp"
#include "composite/pixel_kernels.hpp"
#include "composite/registry.hpp"
#include "composite/shared_arena.hpp"
#include "composite/swap_schedule.hpp"
#include "runtime/comm.hpp"

namespace cinesched {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

Comm world() { return Comm(MPI_COMM_WORLD); }

struct Size {
  int width;
  int height;
};

// Batch image i alternates sizes so that no split divides evenly.
Size size_of(int image) { return image % 2 == 0 ? Size{64, 48} : Size{37, 23}; }

constexpr std::uint64_t kDenseSeeds = 1000;

// Depths come from a handful of values so that equal depths across ranks are
// common; background comes as whole rows (long runs) and as scattered pixels.
// Payload words carry the rank, so a wrong tie-break shows.
Image make_subimage(ImageType type, Size size, int rank, int image, std::uint64_t seed) {
  Image out(type, size.width, size.height);
  std::mt19937_64 rng(seed * 1000003u + std::uint64_t(rank) * 7919u +
                      std::uint64_t(image) * 104729u);
  std::uniform_int_distribution<int> level(0, 5);
  std::uniform_int_distribution<int> percent(0, 99);
  // Rank 1's sub-image of image 2 is empty: a rank with nothing in view.
  const bool empty = rank == 1 && image == 2;
  // Seeds from kDenseSeeds on: every other sub-image has no background.
  const bool dense = seed >= kDenseSeeds;
  const int bg_percent = dense ? 0 : 15 + 10 * (rank % 3);
  for (int y = 0; y < size.height; ++y) {
    const bool bg_row = !dense && (y + rank + image) % 7 == 0;
    for (int x = 0; x < size.width; ++x) {
      const std::size_t p = std::size_t(y) * size.width + x;
      if (empty || bg_row || percent(rng) < bg_percent) continue;
      out.depth()[p] = 0.25f * float(level(rng));
      for (int k = 0; k < out.planes(); ++k) {
        out.plane(k)[p] = (std::uint32_t(rng()) & 0xFFFFFF00u) | std::uint32_t(rank);
      }
    }
  }
  // As a render leaves it: written() bounds the active pixels and drawn()
  // bands their rows' columns (on every other rank and image only the box,
  // as a writer that knows no better leaves it), so that the compositor reads
  // a part of each sub-image and takes the rest as background.
  PixelRect box{size.width, size.height, 0, 0};
  std::vector<int> x0(size.height, size.width), x1(size.height, 0);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      if (std::as_const(out).depth()[std::size_t(y) * size.width + x] == kInf) continue;
      box = {std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x + 1),
             std::max(box.y1, y + 1)};
      x0[y] = std::min(x0[y], x);
      x1[y] = std::max(x1[y], x + 1);
    }
  }
  if ((rank + image) % 2 == 0) {
    out.background_outside(box.empty() ? PixelRect{} : box, bands_of_rows(x0, x1));
  } else {
    out.background_outside(box.empty() ? PixelRect{} : box);
  }
  return out;
}

// Single-rank reference: min over ranks in rank order, the lower rank keeping
// equal depths.
// Whether a's pixel p is the nearer fragment: the smaller depth, then the
// smaller payload words in plane order (composite/pixel_kernels.hpp).
bool nearer(const Image& a, const Image& b, std::size_t p) {
  if (a.depth()[p] != b.depth()[p]) return a.depth()[p] < b.depth()[p];
  for (int k = 0; k < a.planes(); ++k) {
    if (a.plane(k)[p] != b.plane(k)[p]) return a.plane(k)[p] < b.plane(k)[p];
  }
  return false;
}

Image reference(ImageType type, Size size, int ranks, int image, std::uint64_t seed) {
  Image best = make_subimage(type, size, 0, image, seed);
  for (int r = 1; r < ranks; ++r) {
    const Image sub = make_subimage(type, size, r, image, seed);
    for (std::size_t p = 0; p < best.pixels(); ++p) {
      if (nearer(sub, best, p)) {
        best.depth()[p] = sub.depth()[p];
        for (int k = 0; k < best.planes(); ++k) best.plane(k)[p] = sub.plane(k)[p];
      }
    }
  }
  return best;
}

std::size_t mismatches(const Image& a, const Image& b) {
  if (a.type() != b.type() || a.width() != b.width() || a.height() != b.height()) {
    return std::size_t(-1);
  }
  std::size_t bad = 0;
  for (std::size_t p = 0; p < a.pixels(); ++p) {
    bool same =
        std::bit_cast<std::uint32_t>(a.depth()[p]) == std::bit_cast<std::uint32_t>(b.depth()[p]);
    for (int k = 0; k < a.planes(); ++k) same = same && a.plane(k)[p] == b.plane(k)[p];
    bad += same ? 0 : 1;
  }
  return bad;
}

const ImageType kTypes[] = {ImageType::static_color, ImageType::explorable};

// ---------------------------------------------------------------- kernels

// The nearer fragment is the smaller (depth, payload words in plane order):
// equal depths (a quarter of the pixels here) are decided by the payload,
// and words equal up to the last plane by that plane, whatever the caller's
// tie flag says. The same rule is what makes a 1-rank render equal the
// composite of any split (Renderer, SameImages*).
TEST(PixelKernels, KeepTheSmallestDepthThenPayloadForEveryPlaneCount) {
  std::mt19937 rng(7);
  for (int planes : {1, 2, 3}) {
    for (bool ties : {false, true}) {
      for (bool over : {false, true}) {
        const std::size_t n = 131;  // not a multiple of any vector width
        std::vector<float> dd(n), sd(n);
        std::vector<std::uint32_t> dp(n * planes), sp(n * planes);
        for (std::size_t i = 0; i < n; ++i) {
          dd[i] = i % 5 == 0 ? kInf : float(rng() % 4);
          sd[i] = i % 7 == 0 ? kInf : float(rng() % 4);
        }
        // Few word values, so that words are often equal in the first planes.
        for (auto& w : dp) w = rng() % 3 == 0 ? 7u : rng();
        for (auto& w : sp) w = rng() % 3 == 0 ? 7u : rng();
        auto expect_d = dd;
        auto expect_p = dp;
        int decided_by_payload = 0;
        for (std::size_t i = 0; i < n; ++i) {
          bool take = sd[i] < dd[i];
          if (sd[i] == dd[i]) {
            std::vector<std::uint32_t> s, d;
            for (int k = 0; k < planes; ++k) s.push_back(sp[k * n + i]), d.push_back(dp[k * n + i]);
            take = s < d;
            decided_by_payload += s != d;
          }
          if (take) {
            expect_d[i] = sd[i];
            for (int k = 0; k < planes; ++k) expect_p[k * n + i] = sp[k * n + i];
          }
        }
        EXPECT_GT(decided_by_payload, 10);
        if (over) {
          std::vector<float> od(n, -1.0f);
          std::vector<std::uint32_t> op(n * planes, 0xdeadu);
          composite_over({od.data(), op.data(), n}, {dd.data(), dp.data(), n},
                         {sd.data(), sp.data(), n}, n, planes, ties);
          dd = od, dp = op;
        } else {
          composite_into({dd.data(), dp.data(), n}, {sd.data(), sp.data(), n}, n, planes, ties);
        }
        EXPECT_EQ(dd, expect_d) << "planes " << planes << " ties " << ties << " over " << over;
        EXPECT_EQ(dp, expect_p) << "planes " << planes << " ties " << ties << " over " << over;
      }
    }
  }
}

// ---------------------------------------------------------------- encoding

TEST(ActivePixels, RoundTripAcrossDifferentSegmentations) {
  for (ImageType type : kTypes) {
    const Image a = make_subimage(type, {64, 48}, 2, 0, 11);
    const Image b = make_subimage(type, {37, 23}, 0, 1, 11);
    const int planes = a.planes();
    // Sender sees [a | first 100 pixels of b]; receiver splits it elsewhere.
    const std::vector<PixelSegment> src = {
        {{a.depth().data(), a.plane(0).data(), a.pixels()}, a.pixels()},
        {{b.depth().data(), b.plane(0).data(), b.pixels()}, 100}};
    WordBuffer message;
    encode_active_pixels(src, planes, message);
    const std::size_t n = a.pixels() + 100;
    EXPECT_LT(message.size(), max_encoded_words(n, planes)) << "background not skipped";
    Image out(type, int(n), 1);
    const std::vector<PixelSegmentRef> dst = {
        {{out.depth().data(), out.plane(0).data(), out.pixels()}, 1000},
        {{out.depth().data() + 1000, out.plane(0).data() + 1000, out.pixels()}, n - 1000}};
    composite_active_pixels(message, dst, planes, true);
    for (std::size_t p = 0; p < n; ++p) {
      const Image& s = p < a.pixels() ? a : b;
      const std::size_t q = p < a.pixels() ? p : p - a.pixels();
      ASSERT_EQ(out.depth()[p], s.depth()[q]) << p;
      for (int k = 0; k < planes; ++k) ASSERT_EQ(out.plane(k)[p], s.plane(k)[q]) << p;
    }
  }
}

// A segment without pixels is background that is never read: encoded as a
// run in a run-length message, and as background pixels in a raw one.
TEST(ActivePixels, SegmentsWithoutPixelsAreBackground) {
  // Sparse: run-length, the segments without pixels around the image's.
  Image a(ImageType::explorable, 40, 1);
  for (std::size_t p = 0; p < a.pixels(); p += 9) {
    a.depth()[p] = 1.0f + float(p);
    for (int k = 0; k < 3; ++k) a.plane(k)[p] = std::uint32_t(p + k);
  }
  const std::vector<PixelSegment> sparse = {
      {{}, 7}, {{a.depth().data(), a.plane(0).data(), a.pixels()}, a.pixels()}, {{}, 5}};
  WordBuffer message;
  encode_active_pixels(sparse, 3, message);
  EXPECT_NE(message[0], 0xFFFFFFFFu);
  Image onto(ImageType::explorable, 52, 1);
  const PixelSegmentRef all{{onto.depth().data(), onto.plane(0).data(), onto.pixels()}, 52};
  composite_active_pixels(message, {&all, 1}, 3, true);
  for (std::size_t p = 0; p < 52; ++p) {
    const bool inside = p >= 7 && p < 47;
    EXPECT_EQ(onto.depth()[p], inside ? a.depth()[p - 7] : kInf) << p;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(onto.plane(k)[p], inside ? a.plane(k)[p - 7] : 0u);
  }

  // Alternating, starting and ending active: raw, with pixel 11 (background)
  // given as a segment without pixels.
  Image b(ImageType::static_color, 41, 1);
  for (std::size_t p = 0; p < b.pixels(); p += 2) {
    b.depth()[p] = 2.0f;
    b.plane(0)[p] = std::uint32_t(p + 1);
  }
  const PixelsCRef bp{b.depth().data(), b.plane(0).data(), b.pixels()};
  const std::vector<PixelSegment> dense = {
      {bp, 11}, {{}, 1}, {{bp.depth + 12, bp.payload + 12, bp.plane_stride}, 29}};
  encode_active_pixels(dense, 1, message);
  EXPECT_EQ(message[0], 0xFFFFFFFFu);
  Image out(ImageType::static_color, 41, 1);
  const PixelSegmentRef to{{out.depth().data(), out.plane(0).data(), out.pixels()}, 41};
  composite_active_pixels(message, {&to, 1}, 1, true);
  EXPECT_EQ(out, b);
}

// A decode writes every pixel, background runs too, whatever the target held;
// a composite onto background gives the same.
TEST(ActivePixels, DecodeOverwritesWhatTheTargetHeld) {
  for (const bool sparse : {true, false}) {
    Image a(ImageType::explorable, 61, 1);
    for (std::size_t p = 0; p < a.pixels(); p += sparse ? 7 : 1) {
      a.depth()[p] = 1.0f + float(p % 5);
      for (int k = 0; k < 3; ++k) a.plane(k)[p] = std::uint32_t(3 * p + k);
    }
    const PixelSegment seg{pixels_of(std::as_const(a)), a.pixels()};
    WordBuffer message;
    encode_active_pixels({&seg, 1}, 3, message);
    EXPECT_EQ(message[0] == 0xFFFFFFFFu, !sparse);
    Image garbage(ImageType::explorable, 61, 1);
    std::ranges::fill(garbage.depth(), 0.5f);
    for (int k = 0; k < 3; ++k) std::ranges::fill(garbage.plane(k), 9u);
    const PixelSegmentRef dst{pixels_of(garbage), garbage.pixels()};
    decode_active_pixels(message, {&dst, 1}, 3);
    EXPECT_EQ(garbage, a) << "sparse " << sparse;
  }
}

// What a strip marks of a message (composite/swap_composite.cpp): its
// active runs, those closer than the gap merged; a raw message is one run.
TEST(ActivePixels, ActiveRunsOfAMessage) {
  Image image(ImageType::static_color, 100, 1);
  for (int x : {10, 11, 12, 20, 21, 60}) image.depth()[x] = 1.0f;
  const PixelSegment seg{pixels_of(std::as_const(image)), 100};
  WordBuffer message;
  encode_active_pixels({&seg, 1}, 1, message);
  using Runs = std::vector<std::pair<std::size_t, std::size_t>>;
  EXPECT_EQ(active_runs(message, 0), (Runs{{10, 13}, {20, 22}, {60, 61}}));
  EXPECT_EQ(active_runs(message, 10), (Runs{{10, 22}, {60, 61}}));
  EXPECT_EQ(active_runs(message, 1000), (Runs{{10, 61}}));
  for (std::size_t p = 0; p < 100; ++p) image.depth()[p] = 2.0f;
  encode_active_pixels({&seg, 1}, 1, message);
  EXPECT_EQ(active_runs(message, 0), (Runs{{0, 100}}));
  EXPECT_THROW(active_runs(std::vector<std::uint32_t>{5}, 0), std::runtime_error);
}

TEST(ActivePixels, DenseFallsBackToRawAndEmptyIsTiny) {
  Image dense(ImageType::static_color, 50, 1);
  for (std::size_t p = 0; p < dense.pixels(); ++p) dense.depth()[p] = p % 2 ? 1.0f : kInf;
  const PixelSegment seg{{dense.depth().data(), dense.plane(0).data(), 50}, 50};
  WordBuffer message;
  encode_active_pixels({&seg, 1}, 1, message);
  EXPECT_EQ(message.size(), max_encoded_words(50, 1));  // alternating: raw is smaller
  Image out(ImageType::static_color, 50, 1);
  const PixelSegmentRef dst{{out.depth().data(), out.plane(0).data(), 50}, 50};
  composite_active_pixels(message, {&dst, 1}, 1, true);
  EXPECT_EQ(out, dense);

  const Image empty(ImageType::explorable, 64, 48);
  const PixelSegment eseg{{empty.depth().data(), empty.plane(0).data(), empty.pixels()},
                          empty.pixels()};
  encode_active_pixels({&eseg, 1}, 3, message);
  EXPECT_EQ(message.size(), 4u);  // header + one (background, 0) run
}

TEST(ActivePixels, MalformedMessagesThrow) {
  Image out(ImageType::static_color, 10, 1);
  const PixelSegmentRef dst{{out.depth().data(), out.plane(0).data(), 10}, 10};
  const std::vector<std::uint32_t> too_long = {1, 0, 11, 0};
  EXPECT_THROW(composite_active_pixels(too_long, {&dst, 1}, 1, true), std::runtime_error);
  const std::vector<std::uint32_t> short_runs = {1, 0, 9, 0};
  EXPECT_THROW(composite_active_pixels(short_runs, {&dst, 1}, 1, true), std::runtime_error);
  const std::vector<std::uint32_t> truncated = {1, 2, 8, 2, 0};
  EXPECT_THROW(composite_active_pixels(truncated, {&dst, 1}, 1, true), std::runtime_error);
}

// ---------------------------------------------------------------- schedules

TEST(BufferPool, ReceiveBuffersComeBackInAddressOrderAndApart) {
  BufferPool pool(std::size_t(256) << 20);
  const std::size_t words = std::size_t(1) << 18;  // 1 MiB
  std::vector<WordBuffer> taken;
  std::vector<const std::uint32_t*> where;
  for (int i = 0; i < 3; ++i) {
    taken.push_back(pool.take(words, BufferUse::receive));
    where.push_back(taken.back().data());
  }
  std::sort(where.begin(), where.end(), std::less<const std::uint32_t*>());
  // Given back out of order, taken again lowest address first: the n-th
  // receive of a phase lands where the n-th landed before.
  pool.give(std::move(taken[1]), BufferUse::receive);
  pool.give(std::move(taken[2]), BufferUse::receive);
  pool.give(std::move(taken[0]), BufferUse::receive);
  const WordBuffer scratch = pool.take(words);
  EXPECT_TRUE(std::find(where.begin(), where.end(), scratch.data()) == where.end())
      << "a scratch take got a receive buffer";
  for (int i = 0; i < 3; ++i) {
    const WordBuffer again = pool.take(words - 7, BufferUse::receive);
    EXPECT_EQ(again.data(), where[i]) << i;
    EXPECT_EQ(again.size(), words - 7);
  }
}

TEST(Compositor, ParseAndNameEveryRegisteredAlgorithm) {
  ASSERT_EQ(compositors().size(), 3u);
  for (const CompositorEntry& e : compositors()) {
    EXPECT_EQ(parse_compositor(e.name), e.kind);
    EXPECT_EQ(to_string(e.kind), e.name);
  }
  EXPECT_EQ(parse_compositor("radix-k"), CompositorKind::radix_k);
  try {
    parse_compositor("binary_swap");
    FAIL() << "accepted a misspelt name";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("direct-send, binary-swap, radix-k"), std::string::npos)
        << e.what();
  }
}

TEST(SwapSchedule, EveryScheduleTilesTheRangeOncePerMember) {
  CompositeOptions options;
  for (const CompositorEntry& e : compositors()) {
    for (int ranks = 1; ranks <= 13; ++ranks) {
      const SwapSchedule s = e.schedule(ranks, options);
      std::vector<int> slots;
      std::vector<std::pair<std::size_t, std::size_t>> ranges;
      for (int m = 0; m < s.members(); ++m) {
        slots.push_back(s.slot(m));
        ranges.push_back(s.final_range(m, 1000));
        EXPECT_EQ(s.member(s.rank_of(m)), m);
      }
      std::sort(slots.begin(), slots.end());
      std::sort(ranges.begin(), ranges.end());
      for (int m = 0; m < s.members(); ++m) EXPECT_EQ(slots[m], m) << e.name << " P=" << ranks;
      std::size_t at = 0;
      for (const auto& r : ranges) {
        EXPECT_EQ(r.first, at) << e.name << " P=" << ranks;
        at = r.second;
      }
      EXPECT_EQ(at, 1000u) << e.name << " P=" << ranks;
    }
  }
}

TEST(SwapSchedule, BinarySwapFoldsNeighboursIntoAPowerOfTwo) {
  const SwapSchedule s = binary_swap_schedule(7, {});
  EXPECT_EQ(s.members(), 4);
  EXPECT_EQ(s.rounds(), 2);
  for (int r : {1, 3, 5}) {
    EXPECT_EQ(s.folds_into(r), r - 1);
    EXPECT_EQ(s.member(r), -1);
    EXPECT_EQ(s.folded_into_me(r - 1), r);
  }
  EXPECT_EQ(s.member(6), 3);
  EXPECT_EQ(s.folds_into(6), -1);
}

TEST(SwapSchedule, RadixKFactorsLikeIceT) {
  using V = std::vector<int>;
  EXPECT_EQ(radix_k_factors(8, {}), V{8});
  EXPECT_EQ(radix_k_factors(16, {}), (V{8, 2}));
  EXPECT_EQ(radix_k_factors(5, {}), V{5});
  EXPECT_EQ(radix_k_factors(12, {}), (V{6, 2}));
  EXPECT_EQ(radix_k_factors(10, {}), V{10});  // the divisor nearest 8
  EXPECT_EQ(radix_k_factors(20, {}), (V{10, 2}));
  EXPECT_EQ(radix_k_factors(17, {}), V{17});
  EXPECT_EQ(radix_k_factors(34, {}), (V{2, 17}));  // 2 lies within [2, 16), 17 does not
  EXPECT_EQ(radix_k_factors(1, {}), V{});
  const int two[] = {2};
  EXPECT_EQ(radix_k_factors(8, two), (V{2, 2, 2}));
  const int exact[] = {2, 4};
  EXPECT_EQ(radix_k_factors(8, exact), (V{2, 4}));
  const int wrong[] = {3, 3};
  EXPECT_THROW(radix_k_factors(8, wrong), std::invalid_argument);
  const int one[] = {1};
  EXPECT_THROW(radix_k_factors(8, one), std::invalid_argument);
}

// ---------------------------------------------------------------- MPI

TEST(CompositeImage, EveryAlgorithmAndTypeMatchesReferenceOnRoot) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  for (const CompositorEntry& e : compositors()) {
    for (ImageType type : kTypes) {
      for (int root : {0, comm.size() - 1}) {
        for (int image : {0, 1}) {
          const Size size = size_of(image);
          const Image local = make_subimage(type, size, comm.rank(), image, 1);
          CompositeOptions options;
          options.algorithm = e.kind;
          CompositeStats stats;
          const auto result = composite_image(ctx, local, root, options, stats);
          // EXPECT, not ASSERT, in MPI tests: returning early on one rank
          // would leave the others in the next collective.
          EXPECT_EQ(result.has_value(), comm.rank() == root) << e.name;
          if (result) {
            EXPECT_EQ(mismatches(*result, reference(type, size, comm.size(), image, 1)), 0u)
                << e.name << " " << to_string(type) << " root " << root << " image " << image;
          }
          if (comm.size() > 1) {
            EXPECT_GT(stats.bytes_sent + stats.bytes_received, 0u);
          }
        }
      }
    }
  }
}

// Runs one batch, checks every owner's images, then gathers them to rank 0.
void check_batch(CompositeContext& ctx, const CompositeOptions& options, ImageType type, int n,
                 const std::vector<int>& owners, std::uint64_t seed, const std::string& what) {
  const Comm& comm = ctx.comm();
  std::vector<Image> locals;
  for (int i = 0; i < n; ++i)
    locals.push_back(make_subimage(type, size_of(i), comm.rank(), i, seed));
  std::vector<const Image*> ptrs;
  for (const Image& im : locals) ptrs.push_back(&im);
  CompositeStats stats;
  std::vector<Image> owned = multi_composite(ctx, ptrs, owners, options, stats);
  const auto mine = std::count(owners.begin(), owners.end(), comm.rank());
  EXPECT_EQ(std::ptrdiff_t(owned.size()), mine) << what;
  std::size_t j = 0;
  for (int i = 0; i < n && j < owned.size(); ++i) {
    if (owners[i] != comm.rank()) continue;
    EXPECT_EQ(mismatches(owned[j++], reference(type, size_of(i), comm.size(), i, seed)), 0u)
        << what << " image " << i;
  }
  // Every byte sent is received somewhere.
  std::uint64_t local[2] = {stats.bytes_sent, stats.bytes_received};
  std::uint64_t total[2] = {0, 0};
  MPI_Allreduce(local, total, 2, MPI_UINT64_T, MPI_SUM, comm.handle());
  EXPECT_EQ(total[0], total[1]) << what;

  // Gather to root 0 after the fact gives every image, in batch order.
  CompositeStats gstats;
  std::vector<const Image*> owned_ptrs;
  for (const Image& im : owned) owned_ptrs.push_back(&im);
  const std::vector<Image> all = gather_images(ctx, owned_ptrs, owners, 0, gstats);
  if (comm.rank() == 0) {
    EXPECT_EQ(int(all.size()), n) << what;
    for (int i = 0; i < n && i < int(all.size()); ++i) {
      EXPECT_EQ(mismatches(all[i], reference(type, size_of(i), comm.size(), i, seed)), 0u)
          << what << " gathered image " << i;
    }
  } else {
    EXPECT_TRUE(all.empty());
  }
}

TEST(MultiComposite, EveryAlgorithmTypeAndBatchSizeWithDefaultOwners) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  for (const CompositorEntry& e : compositors()) {
    for (ImageType type : kTypes) {
      for (int n : {1, 3, 7}) {
        CompositeOptions options;
        options.algorithm = e.kind;
        check_batch(
            ctx, options, type, n, default_owners(n, comm.size()), 2 + n,
            std::string(e.name) + " " + std::string(to_string(type)) + " n=" + std::to_string(n));
      }
    }
  }
}

TEST(MultiComposite, AllOwnedByOneRankIsCompositeAndGather) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  for (const CompositorEntry& e : compositors()) {
    CompositeOptions options;
    options.algorithm = e.kind;
    const int last = comm.size() - 1;
    check_batch(ctx, options, ImageType::explorable, 5, std::vector<int>(5, last), 17,
                std::string(e.name) + " all on rank " + std::to_string(last));
  }
}

TEST(MultiComposite, ScatteredOwnersAreRedistributed) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  // Owners that do not follow the final parts: most pixels move once more.
  std::vector<int> owners(7);
  for (int i = 0; i < 7; ++i) owners[i] = (3 * i + 1) % comm.size();
  for (const CompositorEntry& e : compositors()) {
    CompositeOptions options;
    options.algorithm = e.kind;
    check_batch(ctx, options, ImageType::static_color, 7, owners, 29,
                std::string(e.name) + " scattered owners");
  }
}

// check_batch with owners i mod P, scattered ones and all on the last rank
// (seeds `seed`, + 2, + 6).
void check_owner_patterns(CompositeContext& ctx, const CompositeOptions& options, ImageType type,
                          std::uint64_t seed, const std::string& what) {
  const int ranks = ctx.comm().size();
  std::vector<int> scattered(7);
  for (int i = 0; i < 7; ++i) scattered[i] = (3 * i + 1) % ranks;
  check_batch(ctx, options, type, 7, default_owners(7, ranks), seed, what);
  check_batch(ctx, options, type, 7, scattered, seed + 2, what + " scattered owners");
  check_batch(ctx, options, type, 5, std::vector<int>(5, ranks - 1), seed + 6,
              what + " all on the last rank");
}

TEST(MultiComposite, TinyChunksSplitEveryMessageAndStrip) {
  const Comm comm = world();
  // A few pixels per message and strip piece: chunk edges fall inside images
  // and parts, and never line up with either.
  for (const std::size_t words : {std::size_t(37), std::size_t(1001)}) {
    CompositeContext chunked(comm, CompositeContext::kDefaultCacheBytes, words);
    for (const CompositorEntry& e : compositors()) {
      CompositeOptions options;
      options.algorithm = e.kind;
      for (ImageType type : kTypes) {
        const std::string what = std::string(e.name) + " " + std::string(to_string(type)) +
                                 " chunk " + std::to_string(words) + " words";
        check_owner_patterns(chunked, options, type, 41, what);
      }
    }
  }
}

// Chunks whose pixels are all active go straight from the sub-images and
// strips (composite/exchange.hpp), and into an owner's output where they are
// the first to reach a part of it in the last round, in chunks that straddle
// images and parts, beside encoded ones (the empty sub-image, chunks below
// the direct minimum).
TEST(MultiComposite, DenseChunksGoStraightFromTheirPixels) {
  const Comm comm = world();
  for (const std::size_t words :
       {CompositeContext::kDefaultChunkWords, std::size_t(1001), std::size_t(4001)}) {
    CompositeContext chunked(comm, CompositeContext::kDefaultCacheBytes, words);
    for (const CompositorEntry& e : compositors()) {
      CompositeOptions options;
      options.algorithm = e.kind;
      for (ImageType type : kTypes) {
        const std::string what = std::string(e.name) + " " + std::string(to_string(type)) +
                                 " dense, chunk " + std::to_string(words) + " words";
        check_owner_patterns(chunked, options, type, kDenseSeeds + 1, what);
        const Image local = make_subimage(type, size_of(0), comm.rank(), 0, kDenseSeeds + 4);
        CompositeStats stats;
        const auto result = composite_image(chunked, local, 0, options, stats);
        if (result) {
          EXPECT_EQ(
              mismatches(*result, reference(type, size_of(0), comm.size(), 0, kDenseSeeds + 4)), 0u)
              << what << " C(i)";
        }
      }
    }
  }
}

TEST(MultiComposite, TinyAndEmptyImagesLeaveSomeRanksNothing) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  for (const CompositorEntry& e : compositors()) {
    const Image tiny = make_subimage(ImageType::explorable, {3, 1}, comm.rank(), 0, 31);
    const Image none(ImageType::explorable, 0, 0);
    const Image* locals[] = {&tiny, &none, &tiny};
    const std::vector<int> owners = default_owners(3, comm.size());
    CompositeOptions options;
    options.algorithm = e.kind;
    CompositeStats stats;
    const std::vector<Image> owned = multi_composite(ctx, locals, owners, options, stats);
    std::size_t j = 0;
    for (int i = 0; i < 3 && j < owned.size(); ++i) {
      if (owners[i] != comm.rank()) continue;
      const Image expect =
          i == 1 ? none : reference(ImageType::explorable, {3, 1}, comm.size(), 0, 31);
      EXPECT_EQ(mismatches(owned[j++], expect), 0u) << e.name << " image " << i;
    }
  }
}

// Images of 6 MiB: a batch goes as groups of about 16 MiB (composite/compositor.cpp),
// one image per group when all go to one rank, and the owners' images come back
// in batch order, equal to the reference, whichever groups they were cut into.
TEST(MultiComposite, BatchesOfLargeImagesGoInGroupsWithTheSameImages) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  const Size size{1024, 768};
  constexpr int n = 3;
  std::vector<Image> locals;
  for (int i = 0; i < n; ++i) {
    locals.push_back(make_subimage(ImageType::static_color, size, comm.rank(), i, 41));
  }
  std::vector<const Image*> ptrs;
  for (const Image& im : locals) ptrs.push_back(&im);
  const int last = comm.size() - 1;
  for (const std::vector<int>& owners :
       {default_owners(n, comm.size()), std::vector<int>(n, last)}) {
    CompositeOptions options;
    options.algorithm = CompositorKind::radix_k;
    CompositeStats stats;
    const std::vector<Image> owned = multi_composite(ctx, ptrs, owners, options, stats);
    EXPECT_EQ(std::ptrdiff_t(owned.size()), std::count(owners.begin(), owners.end(), comm.rank()));
    std::size_t j = 0;
    for (int i = 0; i < n && j < owned.size(); ++i) {
      if (owners[i] != comm.rank()) continue;
      EXPECT_EQ(
          mismatches(owned[j++], reference(ImageType::static_color, size, comm.size(), i, 41)), 0u)
          << "image " << i << (owners[0] == owners[1] ? ", all on one rank" : "");
    }
  }
}

TEST(MultiComposite, EmptyBatchIsANoOp) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  CompositeStats stats;
  EXPECT_TRUE(multi_composite(ctx, {}, {}, {}, stats).empty());
  EXPECT_EQ(stats.bytes_sent, 0u);
}

TEST(GatherImages, WrongOwnedCountThrowsOnEveryRank) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  CompositeStats stats;
  const std::vector<int> owners = default_owners(2, comm.size());
  // Every rank claims one image, but with P > 2 ranks 2.. own none and with
  // P = 1 rank 0 owns two.
  const Image image(ImageType::static_color, 4, 4);
  const Image* owned[] = {&image};
  if (comm.size() != 2) {
    EXPECT_THROW(gather_images(ctx, owned, owners, 0, stats), std::invalid_argument);
  }
  EXPECT_THROW(gather_images(ctx, {}, owners, comm.size(), stats), std::invalid_argument);
}

TEST(MultiComposite, RadixKWithExplicitKVectors) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  std::vector<std::vector<int>> ks = {{2}, {3}, {comm.size()}};
  if (comm.size() == 8) ks.insert(ks.end(), {{2, 4}, {4, 2}, {2, 2, 2}});
  if (comm.size() == 4) ks.push_back({2, 2});
  for (const auto& k : ks) {
    CompositeOptions options;
    options.algorithm = CompositorKind::radix_k;
    options.radix_k = k;
    std::string name = "radix-k k=";
    for (int v : k) name += std::to_string(v) + ",";
    if (k.front() < 2) continue;
    check_batch(ctx, options, ImageType::static_color, 3, default_owners(3, comm.size()), 23, name);
  }
}

TEST(MultiComposite, EqualDepthEverywhereKeepsRankZerosFragments) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  for (const CompositorEntry& e : compositors()) {
    Image local(ImageType::static_color, 33, 17);
    std::fill(local.depth().begin(), local.depth().end(), 1.0f);
    std::fill(local.plane(0).begin(), local.plane(0).end(), std::uint32_t(100 + comm.rank()));
    CompositeOptions options;
    options.algorithm = e.kind;
    CompositeStats stats;
    const auto result = composite_image(ctx, local, 0, options, stats);
    if (result) {
      EXPECT_EQ(std::count(result->plane(0).begin(), result->plane(0).end(), 100u),
                std::ptrdiff_t(result->pixels()))
          << e.name;
    }
  }
}

TEST(MultiComposite, BackgroundIsNotSent) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  const Image empty(ImageType::explorable, 64, 48);
  for (const auto& e : compositors()) {
    CompositeStats stats;
    CompositeOptions options;
    options.algorithm = e.kind;
    const auto result = composite_image(ctx, empty, 0, options, stats);
    // A few run headers per message instead of 16 bytes per pixel; on one
    // rank nothing at all crosses the communicator.
    if (comm.size() == 1) {
      EXPECT_EQ(stats.bytes_sent, 0u) << e.name;
    } else {
      EXPECT_LT(stats.bytes_sent, 256u * std::uint64_t(comm.size())) << e.name;
    }
    if (result) {
      EXPECT_TRUE(*result == empty) << e.name;
    }
  }
}

TEST(MultiComposite, ArgumentErrorsThrowOnEveryRank) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  const Image local(ImageType::static_color, 8, 8);
  const Image* ptrs[1] = {&local};
  CompositeStats stats;
  // Only the last rank names a bad owner; all ranks must still throw.
  const int bad[1] = {comm.rank() == comm.size() - 1 ? comm.size() : 0};
  EXPECT_THROW(multi_composite(ctx, ptrs, bad, {}, stats), std::invalid_argument);
  // Sizes that differ between ranks.
  const Image odd(ImageType::static_color, 8, comm.rank() == 0 ? 9 : 8);
  const Image* odd_ptrs[1] = {&odd};
  const int owners[1] = {0};
  if (comm.size() > 1) {
    EXPECT_THROW(multi_composite(ctx, odd_ptrs, owners, {}, stats), std::invalid_argument);
  }
  CompositeOptions wrong_k;
  wrong_k.algorithm = CompositorKind::radix_k;
  wrong_k.radix_k = {comm.size() + 1, 2};
  EXPECT_THROW(composite_image(ctx, local, 0, wrong_k, stats), std::invalid_argument);
  // Still usable afterwards: nothing was left in flight.
  const auto ok = composite_image(ctx, local, 0, {}, stats);
  EXPECT_EQ(ok.has_value(), comm.rank() == 0);
}

// ---------------------------------------------------------------- shared memory

// `src` copied into an image of `arena`, drawn where src was.
Image in_arena(SharedArena& arena, const Image& src) {
  std::optional<Image> out = arena.try_copy(src);
  if (!out) throw std::runtime_error("test arena too small");
  return std::move(*out);
}

// The batch through the arena against the message path and the reference:
// the same pixels, no byte sent, and the owners' images in their segments.
void check_shared_batch(CompositeContext& ctx, CompositeOptions options, ImageType type, int n,
                        const std::vector<int>& owners, std::uint64_t seed,
                        const std::string& what) {
  const Comm& comm = ctx.comm();
  SharedArena& arena = *ctx.shared_arena();
  std::vector<Image> locals;
  for (int i = 0; i < n; ++i) {
    locals.push_back(in_arena(arena, make_subimage(type, size_of(i), comm.rank(), i, seed)));
  }
  std::vector<const Image*> ptrs;
  for (const Image& im : locals) ptrs.push_back(&im);
  options.transport = CompositeTransport::automatic;
  CompositeStats shared_stats;
  const std::vector<Image> shared = multi_composite(ctx, ptrs, owners, options, shared_stats);
  options.transport = CompositeTransport::messages;
  CompositeStats message_stats;
  const std::vector<Image> messages = multi_composite(ctx, ptrs, owners, options, message_stats);
  EXPECT_EQ(shared_stats.bytes_sent + shared_stats.bytes_received, 0u) << what;
  if (comm.size() > 1 && n > 0) {
    std::uint64_t sent = message_stats.bytes_sent;
    MPI_Allreduce(MPI_IN_PLACE, &sent, 1, MPI_UINT64_T, MPI_SUM, comm.handle());
    EXPECT_GT(sent, 0u) << what << ": the forced message path sent nothing";
  }
  const auto mine = std::count(owners.begin(), owners.end(), comm.rank());
  EXPECT_EQ(std::ptrdiff_t(shared.size()), mine) << what;
  EXPECT_EQ(std::ptrdiff_t(messages.size()), mine) << what;
  std::size_t j = 0;
  for (int i = 0; i < n; ++i) {
    if (owners[i] != comm.rank() || j >= shared.size() || j >= messages.size()) continue;
    EXPECT_TRUE(arena.offset_of(shared[j]).has_value()) << what << " image " << i;
    EXPECT_FALSE(arena.offset_of(messages[j]).has_value()) << what << " image " << i;
    EXPECT_EQ(mismatches(shared[j], messages[j]), 0u) << what << " image " << i;
    EXPECT_EQ(mismatches(shared[j], reference(type, size_of(i), comm.size(), i, seed)), 0u)
        << what << " image " << i;
    ++j;
  }
  // Gathered to rank 0 straight from the owners' segments.
  std::vector<const Image*> owned;
  for (const Image& im : shared) owned.push_back(&im);
  CompositeStats gather_stats;
  const std::vector<Image> gathered = gather_images(ctx, owned, owners, 0, gather_stats);
  EXPECT_EQ(gather_stats.bytes_sent + gather_stats.bytes_received, 0u) << what;
  EXPECT_EQ(gathered.size(), comm.rank() == 0 ? std::size_t(n) : 0u) << what;
  for (int i = 0; i < int(gathered.size()); ++i) {
    EXPECT_EQ(mismatches(gathered[i], reference(type, size_of(i), comm.size(), i, seed)), 0u)
        << what << " gathered image " << i;
  }
}

// Every rank of these tests runs on one node. A node whose shared-memory
// directory cannot hold the arena (a container's 64 MiB /dev/shm at 8
// ranks) composites by messages instead, which the tests above cover: those
// tests are skipped there, saying why; any other refusal fails them.
#define SHARE_NODE_MEMORY_OR_SKIP(ctx, bytes)             \
  do {                                                    \
    std::string why_not;                                  \
    if (!(ctx).share_node_memory((bytes), &why_not)) {    \
      if (why_not.find("no room") != std::string::npos) { \
        GTEST_SKIP() << why_not;                          \
      }                                                   \
      FAIL() << "no node-shared arena: " << why_not;      \
    }                                                     \
  } while (0)

// C(i) at both ends, and batches with default, scattered, all-on-one-rank
// owners and dense sub-images.
void check_owner_patterns(CompositeContext& ctx, const CompositeOptions& options, ImageType type,
                          const std::string& what) {
  const int ranks = ctx.comm().size();
  std::vector<int> scattered(7);
  for (int i = 0; i < 7; ++i) scattered[i] = (3 * i + 1) % ranks;
  for (int root : {0, ranks - 1}) {
    check_shared_batch(ctx, options, type, 1, {root}, 1,
                       what + " C(i) root " + std::to_string(root));
  }
  check_shared_batch(ctx, options, type, 7, default_owners(7, ranks), 3, what + " MC");
  check_shared_batch(ctx, options, type, 7, scattered, 5, what + " scattered owners");
  check_shared_batch(ctx, options, type, 5, std::vector<int>(5, ranks - 1), 9,
                     what + " all on the last rank");
  check_shared_batch(ctx, options, type, 3, default_owners(3, ranks), kDenseSeeds + 1,
                     what + " dense");
}

TEST(SharedComposite, EveryAlgorithmTypeAndOwnerPatternMatchesTheMessagePath) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(8) << 20);
  for (const CompositorEntry& e : compositors()) {
    for (ImageType type : kTypes) {
      CompositeOptions options;
      options.algorithm = e.kind;
      check_owner_patterns(ctx, options, type,
                           std::string(e.name) + " " + std::string(to_string(type)));
    }
  }
  EXPECT_EQ(ctx.shared_arena()->used_bytes(), 0u) << "every block went back";
}

// A batch whose pixels all lie in one image (the others empty on every
// rank), that image at the start, the middle or the end of the batch's long
// run of rows, so the ranks' cuts fall inside it or beside it. Every row is
// still composited once: the same pixels as the message path.
TEST(SharedComposite, AnImbalancedBatchStaysWhole) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(8) << 20);
  SharedArena& arena = *ctx.shared_arena();
  for (ImageType type : kTypes) {
    for (int full : {0, 3, 5}) {
      std::vector<Image> locals;
      for (int i = 0; i < 6; ++i) {
        const Size size = size_of(i);
        locals.push_back(
            in_arena(arena, i == full ? make_subimage(type, size, comm.rank(), i, kDenseSeeds + 7)
                                      : Image(type, size.width, size.height)));
      }
      std::vector<const Image*> ptrs;
      for (const Image& im : locals) ptrs.push_back(&im);
      const std::vector<int> owners = default_owners(6, comm.size());
      CompositeOptions options;
      options.transport = CompositeTransport::shared;
      CompositeStats stats;
      const std::vector<Image> shared = multi_composite(ctx, ptrs, owners, options, stats);
      options.transport = CompositeTransport::messages;
      const std::vector<Image> messages = multi_composite(ctx, ptrs, owners, options, stats);
      ASSERT_EQ(shared.size(), messages.size());
      for (std::size_t j = 0; j < shared.size(); ++j) {
        EXPECT_EQ(mismatches(shared[j], messages[j]), 0u)
            << to_string(type) << " full image " << full << " owned image " << j;
      }
    }
  }
  EXPECT_EQ(arena.used_bytes(), 0u);
}

// Every row of an in-place composite is composited by exactly one rank,
// claimed from the arena's counter: the ranks' in_place_rows add up to the
// batch's rows (a run composited twice counts twice), and outputs handed out
// full of stale pixels and drawn all over (so that every row must be
// written) come back equal to the message path's (a run left out keeps its
// stale pixels). Batches of 1 to 9 images whose row counts are no multiple of
// a claim, narrow and wide (a claim's rows follow the widest), one after
// another with no rank late and with rank 0 or the last late to its first
// claim (the others claim every run, then the late one must claim none and
// the next composite start from where they left the counter).
TEST(SharedComposite, EveryRowIsClaimedByExactlyOneRank) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(8) << 20);
  SharedArena& arena = *ctx.shared_arena();
  ctx.new_shared_image = [&](ImageType t, int w, int h) -> std::optional<Image> {
    std::optional<Image> out = arena.try_take(t, w, h);
    if (!out) return out;
    std::fill(out->depth().begin(), out->depth().end(), 0.125f);
    for (int k = 0; k < out->planes(); ++k) {
      std::fill(out->plane(k).begin(), out->plane(k).end(), 0xdeadbeefu);
    }
    return out;
  };
  int late = -1;
  arena.before_claiming = [&] {
    if (comm.rank() == late) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  };
  for (ImageType type : kTypes) {
    for (int n = 1; n <= 9; ++n) {
      for (int who : {-1, 0, comm.size() - 1}) {
        late = who;
        std::vector<Size> sizes;
        std::uint64_t rows = 0;
        for (int i = 0; i < n; ++i) {
          sizes.push_back({i % 3 == 0 ? 700 : 29 + i, 5 + (7 * i + 3 * n) % 41});
          rows += std::uint64_t(sizes.back().height);
        }
        const std::uint64_t seed = 71 + std::uint64_t(n);
        std::vector<Image> locals;
        std::vector<const Image*> ptrs;
        for (int i = 0; i < n; ++i) {
          locals.push_back(in_arena(arena, make_subimage(type, sizes[i], comm.rank(), i, seed)));
        }
        for (const Image& im : locals) ptrs.push_back(&im);
        const std::vector<int> owners = default_owners(n, comm.size());
        const std::string what = std::string(to_string(type)) + " n=" + std::to_string(n) +
                                 " late rank " + std::to_string(who);
        CompositeOptions options;
        options.transport = CompositeTransport::shared;
        CompositeStats stats;
        const std::vector<Image> shared = multi_composite(ctx, ptrs, owners, options, stats);
        std::uint64_t claimed = stats.in_place_rows;
        MPI_Allreduce(MPI_IN_PLACE, &claimed, 1, MPI_UINT64_T, MPI_SUM, comm.handle());
        EXPECT_EQ(claimed, rows) << what << ": rows composited over all ranks";
        options.transport = CompositeTransport::messages;
        CompositeStats message_stats;
        const std::vector<Image> messages =
            multi_composite(ctx, ptrs, owners, options, message_stats);
        ASSERT_EQ(shared.size(), messages.size()) << what;
        std::size_t j = 0;
        for (int i = 0; i < n; ++i) {
          if (owners[i] != comm.rank()) continue;
          EXPECT_EQ(mismatches(shared[j], messages[j]), 0u) << what << " image " << i;
          ++j;
        }
      }
    }
  }
  arena.before_claiming = nullptr;
  EXPECT_EQ(arena.used_bytes(), 0u);
}

// Outputs recycled without clearing (as a Session's pool hands them back):
// only their drawn bands hold stale pixels, and the next composite clears
// those it does not overwrite.
TEST(SharedComposite, RecycledOutputsHoldNoStalePixels) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(8) << 20);
  SharedArena& arena = *ctx.shared_arena();
  std::vector<Image> spare;
  ctx.new_shared_image = [&](ImageType t, int w, int h) -> std::optional<Image> {
    for (auto it = spare.begin(); it != spare.end(); ++it) {
      if (it->type() != t || it->width() != w || it->height() != h) continue;
      Image image = std::move(*it);
      spare.erase(it);
      return image;
    }
    return arena.try_take(t, w, h);
  };
  const std::vector<int> owners = default_owners(4, comm.size());
  for (ImageType type : kTypes) {
    for (std::uint64_t seed : {51u, 52u, 53u, std::uint32_t(kDenseSeeds) + 5u, 54u}) {
      std::vector<Image> locals;
      std::vector<const Image*> ptrs;
      for (int i = 0; i < 4; ++i) {
        locals.push_back(in_arena(arena, make_subimage(type, size_of(i), comm.rank(), i, seed)));
      }
      for (const Image& im : locals) ptrs.push_back(&im);
      CompositeStats stats;
      std::vector<Image> owned = multi_composite(ctx, ptrs, owners, {}, stats);
      std::size_t j = 0;
      for (int i = 0; i < 4 && j < owned.size(); ++i) {
        if (owners[i] != comm.rank()) continue;
        const Image expect = reference(type, size_of(i), comm.size(), i, seed);
        EXPECT_EQ(mismatches(owned[j], expect), 0u) << "seed " << seed << " image " << i;
        // Background outside what it says it drew.
        Image narrowed = expect;
        for (const PixelRect& band : owned[j].drawn()) narrowed.clear(band);
        EXPECT_TRUE(narrowed == Image(type, expect.width(), expect.height()))
            << "seed " << seed << " image " << i;
        ++j;
      }
      for (Image& image : owned) spare.push_back(std::move(image));
    }
  }
  spare.clear();
}

TEST(SharedComposite, EqualDepthsAndEmptyImagesAsOnTheMessagePath) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(1) << 20);
  SharedArena& arena = *ctx.shared_arena();
  Image flat(ImageType::static_color, 33, 17);
  std::fill(flat.depth().begin(), flat.depth().end(), 1.0f);
  std::fill(flat.plane(0).begin(), flat.plane(0).end(), std::uint32_t(100 + comm.rank()));
  const Image tie = in_arena(arena, flat);
  const Image none = in_arena(arena, Image(ImageType::explorable, 0, 0));
  const Image empty = in_arena(arena, Image(ImageType::explorable, 64, 48));
  CompositeOptions options;
  options.transport = CompositeTransport::shared;
  CompositeStats stats;
  const auto tied = composite_image(ctx, tie, 0, options, stats);
  if (tied) {
    EXPECT_EQ(std::count(tied->plane(0).begin(), tied->plane(0).end(), 100u),
              std::ptrdiff_t(tied->pixels()));
  }
  const Image* locals[] = {&empty, &none, &empty};
  const std::vector<int> owners = default_owners(3, comm.size());
  const std::vector<Image> owned = multi_composite(ctx, locals, owners, options, stats);
  for (const Image& image : owned) {
    EXPECT_TRUE(image == Image(image.type(), image.width(), image.height()));
  }
  EXPECT_EQ(stats.bytes_sent, 0u);
}

// An input outside the arena on one rank: automatic falls back to messages
// on every rank (the same pixels), forced shared throws on every rank, and
// the context stays usable.
TEST(SharedComposite, AnInputOutsideTheArenaFallsBackOrThrowsEverywhere) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(1) << 20);
  const Image heap = make_subimage(ImageType::static_color, size_of(0), comm.rank(), 0, 7);
  const Image shared = in_arena(*ctx.shared_arena(), heap);
  const Image& local = comm.rank() == comm.size() - 1 ? heap : shared;
  CompositeOptions options;
  CompositeStats stats;
  const auto result = composite_image(ctx, local, 0, options, stats);
  if (result) {
    EXPECT_FALSE(ctx.shared_arena()->offset_of(*result).has_value());
    EXPECT_EQ(
        mismatches(*result, reference(ImageType::static_color, size_of(0), comm.size(), 0, 7)), 0u);
  }
  options.transport = CompositeTransport::shared;
  EXPECT_THROW(composite_image(ctx, local, 0, options, stats), std::invalid_argument);
  const auto again = composite_image(ctx, shared, 0, options, stats);
  EXPECT_EQ(again.has_value(), comm.rank() == 0);
  // Without an arena, shared is refused everywhere and automatic sends messages.
  CompositeContext plain(comm);
  EXPECT_THROW(composite_image(plain, heap, 0, options, stats), std::invalid_argument);
}

// An owner whose segment cannot hold its outputs: the message path instead.
TEST(SharedComposite, NoRoomForTheOutputsFallsBackToMessages) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  const std::size_t one = (image_bytes(ImageType::explorable, 64, 48) + 63) / 64 * 64;
  SHARE_NODE_MEMORY_OR_SKIP(ctx, one);
  const Image local = in_arena(
      *ctx.shared_arena(), make_subimage(ImageType::explorable, size_of(0), comm.rank(), 0, 11));
  EXPECT_EQ(ctx.shared_arena()->used_bytes(), one);
  CompositeOptions options;
  CompositeStats stats;
  const auto result = composite_image(ctx, local, 0, options, stats);
  if (result) {
    EXPECT_EQ(mismatches(*result, reference(ImageType::explorable, size_of(0), comm.size(), 0, 11)),
              0u);
  }
  options.transport = CompositeTransport::shared;
  EXPECT_THROW(composite_image(ctx, local, 0, options, stats), std::invalid_argument);
}

// An arena the shared-memory directory cannot hold is refused on every rank
// before Open MPI is asked for it (where it would fail on one rank and leave
// the others waiting, or fault on a page later): automatic composites by
// messages, shared is refused everywhere.
TEST(SharedArena, NoRoomInTheBackingDirectoryIsRefusedOnEveryRank) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  std::string why;
  EXPECT_FALSE(ctx.share_node_memory(std::size_t(1) << 50, &why));
  EXPECT_EQ(ctx.shared_arena(), nullptr);
  EXPECT_NE(why.find("no room"), std::string::npos) << why;
  if (comm.rank() == 0) {
    EXPECT_NE(why.find("needed for"), std::string::npos) << why;
  }
  const Image local = make_subimage(ImageType::static_color, size_of(0), comm.rank(), 0, 13);
  CompositeOptions options;
  CompositeStats stats;
  const auto result = composite_image(ctx, local, 0, options, stats);
  if (result) {
    EXPECT_EQ(
        mismatches(*result, reference(ImageType::static_color, size_of(0), comm.size(), 0, 13)),
        0u);
  }
  options.transport = CompositeTransport::shared;
  EXPECT_THROW(composite_image(ctx, local, 0, options, stats), std::invalid_argument);
  // The context makes an arena that fits afterwards.
  SHARE_NODE_MEMORY_OR_SKIP(ctx, std::size_t(1) << 20);
  EXPECT_NE(ctx.shared_arena(), nullptr);
}

TEST(SharedArena, BlocksStayInTheSegmentAndComeBackMerged) {
  const Comm comm = world();
  CompositeContext ctx(comm);
  const std::size_t block = (image_bytes(ImageType::static_color, 37, 23) + 63) / 64 * 64;
  SHARE_NODE_MEMORY_OR_SKIP(ctx, 4 * block + 10);
  SharedArena& arena = *ctx.shared_arena();
  EXPECT_EQ(arena.bytes(), 4 * block + 10 - (4 * block + 10) % 64);
  std::vector<Image> taken;
  while (auto image = arena.try_take(ImageType::static_color, 37, 23)) {
    taken.push_back(std::move(*image));
  }
  EXPECT_EQ(taken.size(), 4u);
  EXPECT_EQ(arena.used_bytes(), 4 * block);
  EXPECT_LE(arena.used_bytes(), arena.bytes());
  // Freed out of order, the blocks merge back into room for one large image.
  taken.erase(taken.begin() + 1);
  taken.erase(taken.begin() + 2);
  taken.clear();
  EXPECT_EQ(arena.used_bytes(), 0u);
  EXPECT_TRUE(arena.try_take(ImageType::static_color, 1, int(4 * block / 8)).has_value());
  // A copy owns its memory; a reset to a larger shape leaves the arena.
  Image a = *arena.try_take(ImageType::static_color, 37, 23);
  const Image copy = a;
  EXPECT_FALSE(arena.offset_of(copy).has_value());
  a.reset(ImageType::explorable, 64, 64);
  EXPECT_FALSE(arena.offset_of(a).has_value());
  EXPECT_EQ(arena.used_bytes(), 0u);
}

TEST(CompositeTransport, ParseAndNameEveryValue) {
  for (const CompositeTransport t :
       {CompositeTransport::automatic, CompositeTransport::messages, CompositeTransport::shared}) {
    EXPECT_EQ(parse_composite_transport(to_string(t)), t);
  }
  try {
    parse_composite_transport("pipes");
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("auto, messages, shared"), std::string::npos);
  }
}

}  // namespace
}  // namespace cinesched
