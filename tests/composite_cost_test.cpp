// The compositing cost model: rounds, bytes and the fit, against hand-worked cases.
#include "composite/composite_cost.hpp"

#include <gtest/gtest.h>

namespace cinesched {
namespace {

constexpr std::size_t kPixels = 1000;
constexpr int kBpp = 8;

CompositeBatch batch(int ranks, int images, const std::vector<double>& active,
                     const std::vector<int>& owners) {
  return {.ranks = ranks,
          .images = images,
          .pixels = kPixels,
          .bytes_per_pixel = kBpp,
          .active = active,
          .owners = owners};
}

TEST(CompositeCost, DenseDirectSendOfOneImageOnTwoRanks) {
  std::vector<double> active{kPixels, kPixels};
  std::vector<int> owners{0};
  auto work = composite_work(batch(2, 1, active, owners), {});
  // Round 0: each rank sends the half it does not keep; then rank 1 sends
  // its composited half to rank 0, the image's owner.
  EXPECT_DOUBLE_EQ(work[0].rounds, 2);
  EXPECT_DOUBLE_EQ(work[0].bytes_out, kPixels / 2 * kBpp);
  EXPECT_DOUBLE_EQ(work[0].bytes_in, kPixels * kBpp);
  EXPECT_DOUBLE_EQ(work[1].bytes_out, kPixels * kBpp);
  EXPECT_DOUBLE_EQ(work[1].bytes_in, kPixels / 2 * kBpp);
}

TEST(CompositeCost, OnlyActivePixelsTravel) {
  std::vector<double> active{0, 0, 0, 0};
  std::vector<int> owners{0, 1};
  for (auto& w : composite_work(batch(2, 2, active, owners), {})) {
    EXPECT_EQ(w.bytes_out + w.bytes_in, 0);
  }
  std::vector<double> half{kPixels / 2, kPixels / 2, kPixels / 2, kPixels / 2};
  auto dense = composite_work(batch(2, 2, std::vector<double>(4, kPixels), owners), {});
  auto sparse = composite_work(batch(2, 2, half, owners), {});
  EXPECT_DOUBLE_EQ(sparse[0].bytes_out * 2, dense[0].bytes_out);
}

TEST(CompositeCost, ABatchOfAMultipleOfTheRanksNeedsNoFinalRound) {
  std::vector<double> active(2 * 4, kPixels);
  std::vector<int> owners{0, 1, 0, 1};
  auto work = composite_work(batch(2, 4, active, owners), {});
  EXPECT_DOUBLE_EQ(work[0].rounds, 1);
  EXPECT_DOUBLE_EQ(work[0].bytes_out, work[0].bytes_in);
}

TEST(CompositeCost, BinarySwapOnThreeRanksFoldsFirst) {
  std::vector<double> active(3, kPixels);
  std::vector<int> owners{0};
  CompositeOptions options{.algorithm = CompositorKind::binary_swap};
  auto work = composite_work(batch(3, 1, active, owners), options);
  EXPECT_DOUBLE_EQ(work[0].rounds, 3);  // fold, one round of pairs, final parts to rank 0
  double folded_out = 0;
  for (const auto& w : work) folded_out = std::max(folded_out, w.bytes_out);
  EXPECT_DOUBLE_EQ(folded_out, kPixels * kBpp);  // the folding rank sends its whole image
}

TEST(CompositeCost, GatherMovesTheComposedImagesNotOnRoot) {
  std::vector<double> active{300, 500, 400, 900};  // [p * 2 + k]
  std::vector<int> owners{0, 1};
  auto work = gather_work(batch(2, 2, active, owners), 0);
  EXPECT_DOUBLE_EQ(work[0].bytes_in, kPixels * kBpp);  // image 1: 500 + 900, capped at pixels
  EXPECT_DOUBLE_EQ(work[1].bytes_out, kPixels * kBpp);
  EXPECT_DOUBLE_EQ(work[0].rounds, 1);
  std::vector<int> on_root{0, 0};
  EXPECT_DOUBLE_EQ(gather_work(batch(2, 2, active, on_root), 0)[0].rounds, 0);
}

// A gather copies what it receives (no blending) and its root receives
// with its node's bandwidth to itself, where the senders share theirs.
TEST(CompositeCost, AGatherCopiesAndItsRootHasTheNodesBandwidth) {
  std::vector<double> active{300, 500, 400, 900};
  std::vector<int> owners{0, 1};
  const auto work = gather_work(batch(2, 2, active, owners), 0);
  EXPECT_DOUBLE_EQ(work[0].copied_bytes, work[0].bytes_in);
  EXPECT_DOUBLE_EQ(work[1].copied_bytes, work[1].bytes_out);
  EXPECT_DOUBLE_EQ(work[0].bytes_in_alone, work[0].bytes_in);
  EXPECT_DOUBLE_EQ(work[1].bytes_in_alone, 0);
  NetworkModel n{.latency_seconds = 0,
                 .message_seconds = 0,
                 .bandwidth_bytes_per_second = 1e3,
                 .composite_bytes_per_second = 1,
                 .scan_pixels_per_second = 1e12,
                 .node_bandwidth_bytes_per_second = 16e3};
  const double bytes = kPixels * kBpp;
  // No blend term (it would be 8000 s at 1 byte/s); the root at 16x the sender's bandwidth.
  EXPECT_NEAR(work_seconds(work[0], n), bytes / 16e3 + kPixels / 1e12, 1e-12);  // image 1 only
  EXPECT_NEAR(work_seconds(work[1], n), bytes / 1e3 + kPixels / 1e12, 1e-12);
  n.node_bandwidth_bytes_per_second = 0;  // unset: a rank's share
  EXPECT_NEAR(work_seconds(work[0], n), bytes / 1e3 + kPixels / 1e12, 1e-12);
  EXPECT_DOUBLE_EQ(network_preset("gemini").node_bandwidth_bytes_per_second, 5.8e9);
}

// With every image owned by rank 0 the final parts go there in one step,
// received as a gather's root receives: at the node's bandwidth.
TEST(CompositeCost, AOneStepCompositeCostsNoMoreThanCompositeThenGather) {
  const int P = 4, n = 3;
  std::vector<double> active(P * n, 0.4 * kPixels);
  const std::vector<int> round_robin{0, 1, 2}, on_root(n, 0);
  const CompositeOptions direct{};
  const auto one_step = composite_work(batch(P, n, active, on_root), direct);
  const auto two_steps = composite_work(batch(P, n, active, round_robin), direct);
  const auto gather = gather_work(batch(P, n, active, round_robin), 0);
  EXPECT_GT(one_step[0].bytes_in_alone, 0);
  // Only the final parts arrive alone; the round's come while every rank receives.
  EXPECT_LT(one_step[0].bytes_in_alone, one_step[0].bytes_in);
  for (int p = 1; p < P; ++p) EXPECT_DOUBLE_EQ(one_step[p].bytes_in_alone, 0);
  for (const char* name : {"gemini", "shared-memory"}) {
    const NetworkModel net = network_preset(name);
    EXPECT_LT(collective_seconds(one_step, net),
              collective_seconds(two_steps, net) + collective_seconds(gather, net))
        << name;
  }
}

TEST(CompositeCost, TheFitRecoversBothRatesOfSyntheticSamples) {
  const NetworkModel preset = network_preset("shared-memory");
  NetworkModel truth = preset;
  truth.composite_bytes_per_second = 1.1e9;
  truth.scan_pixels_per_second = 0.25e9;
  // {rounds, messages, bytes out, bytes in, pixels}: active pixels differ
  // while scanned ones need not, as in the C(i) of a traditional run.
  std::vector<CompositeWork> work{
      {1, 2, 4e6, 8e6, 1e6}, {1, 2, 1e6, 1e6, 1e6}, {1, 2, 0, 5e6, 1e6}, {2, 4, 3e6, 3e6, 2e6}};
  std::vector<double> seconds;
  for (const auto& w : work) seconds.push_back(work_seconds(w, truth));
  NetworkModel fitted = fit_network(work, seconds, preset);
  EXPECT_DOUBLE_EQ(fitted.latency_seconds, preset.latency_seconds);
  EXPECT_NEAR(fitted.composite_bytes_per_second, 1.1e9, 1e3);
  EXPECT_NEAR(fitted.scan_pixels_per_second, 0.25e9, 1e2);
  // Two samples cannot separate the rates: one factor scales both, and the
  // model then meets the samples' total.
  NetworkModel two = fit_network(std::span(work).first(2), std::span(seconds).first(2), preset);
  EXPECT_DOUBLE_EQ(two.latency_seconds, preset.latency_seconds);
  EXPECT_NEAR(two.composite_bytes_per_second / two.scan_pixels_per_second,
              preset.composite_bytes_per_second / preset.scan_pixels_per_second, 1e-6);
  EXPECT_NEAR(work_seconds(work[0], two) + work_seconds(work[1], two), seconds[0] + seconds[1],
              1e-12);
  // Nothing composited or scanned: the latency absorbs the rest.
  std::vector<CompositeWork> bare{{2, 2, 0, 0, 0}};
  truth.latency_seconds = 3e-3;
  std::vector<double> bare_seconds{work_seconds(bare[0], truth)};
  NetworkModel rounds_only = fit_network(bare, bare_seconds, preset);
  EXPECT_NEAR(rounds_only.latency_seconds, 3e-3, 1e-9);
  EXPECT_DOUBLE_EQ(rounds_only.composite_bytes_per_second, preset.composite_bytes_per_second);
}

// In place (composite/shared_composite.hpp): each rank composites its
// contiguous share of the batch's pixels from every rank's drawn bands;
// nothing is sent. One image whose drawn bands lie in its first half loads
// rank 0 alone; two such images in a batch give each rank one.
TEST(CompositeCost, InPlaceCompositesReadTheDrawnBandsOfTheirShareAndSendNothing) {
  std::vector<double> active{300, 300, 100, 100};   // [p * 2 + k]
  std::vector<double> written{500, 500, 500, 500};  // rows 0..499 of each image
  std::vector<double> first{0, 0, 0, 0};
  std::vector<double> drawn{400, 400, 200, 200};
  std::vector<int> owners{0, 1};
  const CompositeOptions in_place{.transport = CompositeTransport::shared};
  std::vector<double> one_active{300, 100}, one_written{500, 500}, one_first{0, 0},
      one_drawn{400, 200};
  std::vector<int> one_owner{0};
  auto one = batch(2, 1, one_active, one_owner);
  one.written = one_written, one.written_first = one_first, one.drawn = one_drawn;
  auto work = composite_work(one, in_place);
  // The image reads 400 + 200 drawn pixels and writes the 500 their spans
  // cover, all in rows [0, 500); the ranks claim those rows as they come
  // free, so each does half of it, not the half of the image that holds them.
  EXPECT_DOUBLE_EQ(work[0].pixels, (600 + 500) / 2.0);
  EXPECT_DOUBLE_EQ(work[1].pixels, (600 + 500) / 2.0);
  for (const CompositeWork& w : work) {
    EXPECT_DOUBLE_EQ(w.rounds, 2);  // the allgather and the barrier
    EXPECT_DOUBLE_EQ(w.messages, 0);
    EXPECT_DOUBLE_EQ(w.bytes_out + w.bytes_in, 0);
  }
  auto two = batch(2, 2, active, owners);
  two.written = written, two.written_first = first, two.drawn = drawn;
  work = composite_work(two, in_place);
  EXPECT_DOUBLE_EQ(work[0].pixels, 1100);
  EXPECT_DOUBLE_EQ(work[1].pixels, 1100);
  // The message path of the same batch sends bytes.
  EXPECT_GT(composite_work(two, {})[0].bytes_out, 0);
  // In place, root copies every image of a gather whole, its own too, at
  // its node's bandwidth: nothing scanned or blended, nothing sent.
  auto gathered = gather_work(two, 0, CompositeTransport::shared);
  EXPECT_DOUBLE_EQ(gathered[0].bytes_in_alone, 2 * kPixels * kBpp);
  EXPECT_DOUBLE_EQ(gathered[0].copied_bytes, 2 * kPixels * kBpp);
  EXPECT_DOUBLE_EQ(gathered[0].pixels + gathered[1].pixels, 0);
  EXPECT_DOUBLE_EQ(gathered[1].bytes_out, 0);
  // Fitted to in-place samples (no byte blended), only the scan rate moves.
  const NetworkModel preset = network_preset("shared-memory");
  NetworkModel truth = preset;
  truth.scan_pixels_per_second = 0.5e9;
  std::vector<CompositeWork> samples{work[0]};
  std::vector<double> seconds{work_seconds(work[0], truth)};
  NetworkModel fitted = fit_network(samples, seconds, preset);
  EXPECT_NEAR(fitted.scan_pixels_per_second, 0.5e9, 1e3);
  EXPECT_DOUBLE_EQ(fitted.composite_bytes_per_second, preset.composite_bytes_per_second);
}

TEST(CompositeCost, EveryRoundScansTheRangeItHoldsActiveOrNot) {
  std::vector<double> empty{0, 0};  // [p * 1 + k]: nothing active anywhere
  std::vector<int> owners{0};
  auto work = composite_work(batch(2, 1, empty, owners), {});
  // Sends half and keeps half: scans all; the half that arrives lands on
  // background it clears, as a gather's root does.
  EXPECT_DOUBLE_EQ(work[0].pixels, kPixels + kPixels / 2);
  EXPECT_DOUBLE_EQ(work[0].bytes_out + work[0].bytes_in, 0);
}

// Of its own sub-images a rank reads only the written spans: its first round
// scans the spans' share of the parts it sends and copies the part it keeps;
// later rounds hold strips and scan them whole.
TEST(CompositeCost, TheFirstRoundReadsOnlyTheWrittenSpans) {
  std::vector<double> active{10, 10, 10, 10};  // [p * 1 + k], 4 ranks, 1 image
  std::vector<int> owners{0};
  CompositeOptions binary;
  binary.algorithm = CompositorKind::binary_swap;
  const auto whole = composite_work(batch(4, 1, active, owners), binary);
  std::vector<double> written{100, 0, kPixels, 100};
  CompositeBatch b = batch(4, 1, active, owners);
  b.written = written;
  const auto spans = composite_work(b, binary);
  // Round 0 sends half: whole 1000 scanned, spans written/2 plus the kept 500.
  for (int p = 0; p < 4; ++p) {
    EXPECT_DOUBLE_EQ(whole[p].pixels - spans[p].pixels, (kPixels - written[p]) / 2) << p;
    EXPECT_DOUBLE_EQ(whole[p].bytes_out, spans[p].bytes_out) << p;
  }
  std::vector<double> too_few{1, 2, 3};
  b.written = too_few;
  EXPECT_THROW(composite_work(b, binary), std::invalid_argument);
}

// Where bands say what was drawn, the first round reads only those: the rest
// of the written span is known background.
TEST(CompositeCost, TheFirstRoundReadsOnlyTheDrawnBands) {
  std::vector<double> active{10, 10, 10, 10};
  std::vector<int> owners{0};
  CompositeOptions binary;
  binary.algorithm = CompositorKind::binary_swap;
  std::vector<double> written{100, 0, kPixels, 100}, drawn{50, 0, kPixels / 2, 100};
  CompositeBatch b = batch(4, 1, active, owners);
  b.written = written;
  const auto spans = composite_work(b, binary);
  b.drawn = drawn;
  const auto bands = composite_work(b, binary);
  for (int p = 0; p < 4; ++p) {
    EXPECT_DOUBLE_EQ(spans[p].pixels - bands[p].pixels, (written[p] - drawn[p]) / 2) << p;
    EXPECT_DOUBLE_EQ(spans[p].bytes_out, bands[p].bytes_out) << p;
  }
  std::vector<double> too_few{1, 2, 3};
  b.drawn = too_few;
  EXPECT_THROW(composite_work(b, binary), std::invalid_argument);
}

// A part a rank composited (a strip) is scanned where it may hold active
// pixels, not whole: in rounds after the first and for its final parts.
TEST(CompositeCost, StripsAreScannedWhereTheirActivePixelsLie) {
  std::vector<double> sparse_active{10, 10, 10, 10}, dense_active(4, kPixels);
  std::vector<int> owners{0};
  CompositeOptions binary;
  binary.algorithm = CompositorKind::binary_swap;
  const auto sparse = composite_work(batch(4, 1, sparse_active, owners), binary);
  const auto dense = composite_work(batch(4, 1, dense_active, owners), binary);
  // Round 1 sends half of a 500-pixel strip, and ranks 1-3 send a final
  // quarter: dense, all of those pixels; sparse, at most its 40.
  for (int p = 0; p < 4; ++p) {
    const double strip_sends = kPixels / 4 + (p == 0 ? 0 : kPixels / 4);
    EXPECT_GE(dense[p].pixels - sparse[p].pixels, strip_sends - 40) << p;
  }
}

// The paper's second reason for batching (its section 5.1.3): one image's
// active pixels pile onto the few ranks whose parts its footprints cover,
// where in a batch each part holds pixels of other images' footprints too.
TEST(CompositeCost, OneImagesPixelsPileOntoAFewRanksWhereABatchSpreadsThem) {
  const int P = 4;
  const CompositeOptions direct{};  // one round: member j keeps part j
  // Every rank's 100 active pixels lie in the first quarter of the image.
  std::vector<double> active(P, 100), written(P, kPixels / 4), first(P, 0);
  const std::vector<int> on_root{0};
  CompositeBatch piled = batch(P, 1, active, on_root);
  piled.written = written;
  piled.written_first = first;
  const auto one = composite_work(piled, direct);
  // Part 0, rank 0's, gets every other rank's pixels, the others none; and
  // since every pixel lies in part 0, the final parts carry none.
  EXPECT_DOUBLE_EQ(one[0].bytes_in, 3 * 100 * kBpp);
  for (int p = 1; p < P; ++p) {
    EXPECT_DOUBLE_EQ(one[p].bytes_in, 0) << p;
    EXPECT_DOUBLE_EQ(one[p].bytes_out, 100 * kBpp) << p;
  }
  // Where the spans' place is unknown, the pixels spread over the image:
  // each part gets a quarter of every rank's, and rank 0 then the other
  // three parts' (4 x 25 pixels each).
  piled.written_first = {};
  const auto spread = composite_work(piled, direct);
  for (int p = 1; p < P; ++p) EXPECT_DOUBLE_EQ(spread[p].bytes_in, 3 * 25 * kBpp) << p;
  EXPECT_DOUBLE_EQ(spread[0].bytes_in, (3 * 25 + 3 * 100) * kBpp);
  // Four such images in one batch: each part is one image's, all its
  // footprints' pixels, so every rank receives what part 0 did above.
  std::vector<double> active4(P * 4, 100), written4(P * 4, kPixels / 4), first4(P * 4, 0);
  const std::vector<int> owners4{0, 1, 2, 3};
  CompositeBatch batch4 = batch(P, 4, active4, owners4);
  batch4.written = written4;
  batch4.written_first = first4;
  const auto four = composite_work(batch4, direct);
  for (int p = 0; p < P; ++p) EXPECT_DOUBLE_EQ(four[p].bytes_in, 3 * 100 * kBpp) << p;
  // Per image the batch's busiest rank receives a quarter of the single image's.
  EXPECT_DOUBLE_EQ(four[1].bytes_in / 4, one[0].bytes_in / 4);
  const NetworkModel net = network_preset("cab");
  EXPECT_LT(collective_seconds(four, net) / 4, collective_seconds(one, net));
  // Spans that reach past the image are refused by their readers; here a
  // span's place without its length is a mismatch.
  CompositeBatch no_length = piled;
  no_length.written = {};
  no_length.written_first = first;
  EXPECT_THROW(composite_work(no_length, direct), std::invalid_argument);
}

TEST(CompositeCost, NetworksByNameOrJsonAndTheirErrors) {
  EXPECT_EQ(network_preset("gemini").name, "gemini");
  try {
    network_preset("infiniband");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("shared-memory, gemini"), std::string::npos);
  }
  nlohmann::json j{{"latency_seconds", 1e-6},
                   {"message_seconds", 1e-7},
                   {"bandwidth_bytes_per_second", 1e10},
                   {"composite_bytes_per_second", 2e9},
                   {"scan_pixels_per_second", 5e8},
                   {"node_bandwidth_bytes_per_second", 2e10}};
  EXPECT_DOUBLE_EQ(network_from_json(j).bandwidth_bytes_per_second, 1e10);
  EXPECT_DOUBLE_EQ(network_from_json(j).scan_pixels_per_second, 5e8);
  // Every rate is stated: none is this machine's by default.
  for (const char* rate : {"scan_pixels_per_second", "node_bandwidth_bytes_per_second"}) {
    nlohmann::json missing = j;
    missing.erase(rate);
    try {
      network_from_json(missing);
      FAIL() << rate;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("missing '") + rate + "'"),
                std::string::npos);
    }
  }
  nlohmann::json typo = j;
  typo["scan_pixel_per_second"] = 1e9;
  try {
    network_from_json(typo);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'scan_pixel_per_second' (allowed: name, "
                                         "latency_seconds, message_seconds"),
              std::string::npos);
  }
  j.erase("message_seconds");
  EXPECT_THROW(network_from_json(j), std::invalid_argument);
  j["message_seconds"] = -1;
  try {
    network_from_json(j);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'message_seconds' must be a number > 0"),
              std::string::npos);
  }
  // A name that is not a string was nlohmann's type_error (found with the
  // value_parsers fuzz target's --network FILE mode).
  j["message_seconds"] = 1e-7;
  j["name"] = 5;
  try {
    network_from_json(j);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'name' must be a string"), std::string::npos);
  }
  j["name"] = "ib";
  EXPECT_EQ(network_from_json(j).name, "ib");
}

}  // namespace
}  // namespace cinesched
