// The pieces of `cinesched synth-trace`: --ranks parsing, the measured size,
// the summaries, a small real measurement and the output file's rules.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "study/rank_counts.hpp"
#include "study/synth_trace.hpp"
#include "study/synth_trace_file.hpp"

namespace cinesched {
namespace {

namespace fs = std::filesystem;

TEST(RankCounts, CubeRangeIsThePapersPhaseTwo) {
  EXPECT_EQ(parse_rank_counts("512..4096"),
            (std::vector<int>{512, 729, 1000, 1331, 1728, 2197, 2744, 3375, 4096}));
  EXPECT_EQ(parse_rank_counts("1..8"), (std::vector<int>{1, 8}));
  EXPECT_EQ(parse_rank_counts("100..125"), (std::vector<int>{125}));
}

TEST(RankCounts, SingleAndListsKeepTheirOrder) {
  EXPECT_EQ(parse_rank_counts("6"), (std::vector<int>{6}));
  EXPECT_EQ(parse_rank_counts("27,8,12"), (std::vector<int>{27, 8, 12}));
  EXPECT_EQ(parse_rank_counts("2,8..27"), (std::vector<int>{2, 8, 27}));
  EXPECT_EQ(parse_rank_counts("65536"), (std::vector<int>{65536}));
}

TEST(RankCounts, BadFormsNameTheAllowedOnes) {
  for (const char* bad : {"", "0", "-8", "abc", "8,", ",8", "8,,27", "8x", "8..", "..8", "65537",
                          "1e3", "8..27..64"}) {
    try {
      parse_rank_counts(bad);
      ADD_FAILURE() << "'" << bad << "' was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("A..B"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(parse_rank_counts("28..63"), std::invalid_argument);  // no cube
  EXPECT_THROW(parse_rank_counts("64..8"), std::invalid_argument);   // A > B
  EXPECT_THROW(parse_rank_counts("8,8"), std::invalid_argument);     // twice
  EXPECT_THROW(parse_rank_counts("8,1..8"), std::invalid_argument);  // twice, via a range
}

TEST(MeasuredSize, LongSideScaledKeepingTheAspect) {
  int w = 0, h = 0;
  default_measured_size(1024, 1024, 256, w, h);
  EXPECT_EQ(w, 256);
  EXPECT_EQ(h, 256);
  default_measured_size(1920, 1080, 256, w, h);
  EXPECT_EQ(w, 256);
  EXPECT_EQ(h, 144);
  default_measured_size(100, 2000, 256, w, h);
  EXPECT_EQ(w, 13);
  EXPECT_EQ(h, 256);
  default_measured_size(200, 100, 256, w, h);  // already small: unchanged
  EXPECT_EQ(w, 200);
  EXPECT_EQ(h, 100);
  EXPECT_TRUE(same_aspect(1920, 1080, 256, 144));
  EXPECT_TRUE(same_aspect(1000, 700, 128, 90));  // 89.6 rounded
  EXPECT_FALSE(same_aspect(1024, 1024, 128, 64));
  EXPECT_FALSE(same_aspect(1024, 768, 128, 128));
}

TEST(RankCountTrace, SumOfMaxIsAtLeastMaxOfSum) {
  RankCountTrace t;
  t.ranks = 3;
  t.per_rank = {{10, {1.0, 0.0, 2.0}, {5, 0, 9}},
                {30, {0.5, 3.0, 0.5}, {1, 9, 1}},
                {0, {0.0, 0.0, 0.0}, {0, 0, 0}}};
  EXPECT_DOUBLE_EQ(t.sum_of_max(), 1.0 + 3.0 + 2.0);  // eq. 1's render part
  EXPECT_DOUBLE_EQ(t.max_of_sum(), 4.0);              // eqs. 2-4
  EXPECT_EQ(t.ranks_with_geometry(), 2);
  EXPECT_DOUBLE_EQ(t.max_over_mean_triangles(), 30.0 / (40.0 / 3.0));
  RankCountTrace none;
  none.ranks = 1;
  none.per_rank = {{0, {0.0}, {0}}};
  EXPECT_EQ(none.max_over_mean_triangles(), 0.0);
}

SynthTraceConfig tiny_config() {
  SynthTraceConfig c;
  c.workload = parse_workload("imbalanced");
  c.images = 3;
  c.width = c.height = 64;
  c.measured_width = c.measured_height = 32;
  c.cells = 12;
  c.rank_counts = {8, 27};
  c.threads = 2;
  c.repeat = 1;
  c.ray_sample = 1;  // every packet: active pixels are the reduced counts times the scale
  return c;
}

TEST(MeasureSynthTrace, EveryRankOfEveryCountWithEmptyBlocksAtZero) {
  const SynthTraceConfig c = tiny_config();
  std::size_t reports = 0;
  const SynthTrace t = measure_synth_trace(c, [&](const SynthTraceProgress& p) {
    ++reports;
    EXPECT_LE(p.done, p.total);
  });
  // One report per block of each rank count and per checked block.
  EXPECT_EQ(reports, 8 + 27 + std::size_t(6));
  EXPECT_DOUBLE_EQ(t.scale, 4.0);
  ASSERT_EQ(t.rank_counts.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    const RankCountTrace& rc = t.rank_counts[k];
    EXPECT_EQ(rc.ranks, c.rank_counts[k]);
    ASSERT_EQ(int(rc.per_rank.size()), rc.ranks);
    for (const RankCosts& r : rc.per_rank) {
      ASSERT_EQ(int(r.render_costs.size()), c.images);
      ASSERT_EQ(int(r.active_pixels.size()), c.images);
      for (int i = 0; i < c.images; ++i) {
        EXPECT_TRUE(std::isfinite(r.render_costs[i]));
        EXPECT_GE(r.render_costs[i], 0.0);
        EXPECT_EQ(r.triangles == 0, r.render_costs[i] == 0.0);
        // Scaled counts are multiples of the scale.
        EXPECT_EQ(r.active_pixels[i] % 4, 0);
        if (r.triangles == 0) {
          EXPECT_EQ(r.active_pixels[i], 0);
        }
      }
    }
    EXPECT_GE(rc.sum_of_max(), rc.max_of_sum());
  }
  // The imbalanced workload on 3^3 blocks: the centre block has no faces.
  EXPECT_EQ(t.rank_counts[1].per_rank[13].triangles, 0u);
  EXPECT_EQ(t.rank_counts[1].ranks_with_geometry(), 26);
  // Of the 8 blocks of the 2^3 grid the 4 costliest and the 4 around the
  // median (ranks 2..5 in cost order) overlap in two: 6 blocks, two views each.
  EXPECT_EQ(t.scaling_check.size(), 12u);
  for (const ScalingCheck& s : t.scaling_check) {
    EXPECT_GT(s.measured_full_seconds, 0);
    EXPECT_EQ(s.scaled_seconds, t.rank_counts[0].per_rank[s.rank].render_costs[s.image]);
  }
}

// A sample's time and hits count for the share of the traced tiles it
// traced, times the pixel scale; the traced tiles add their share of the
// clear of a full-size image, and a view the footprint misses costs nothing.
TEST(MeasureSynthTrace, ACostIsTheTracedTilesClearPlusTheScaledSample) {
  const SampleScaling scaling{.fill_seconds = 0.010, .pixel_scale = 4, .measured_pixels = 1000};
  const RenderSample sample{.tile_pixels = 200, .sampled_pixels = 25, .sampled_hits = 10};
  EXPECT_DOUBLE_EQ(scaling.cost(0.001, sample), 0.010 * 0.2 + 0.001 * 8 * 4);
  EXPECT_EQ(scaling.active_pixels(sample), 10 * 8 * 4);
  EXPECT_DOUBLE_EQ(scaling.cost(0.0, {}), 0.0);  // nothing in view: nothing written or cleared
  EXPECT_EQ(scaling.active_pixels({}), 0);
  const RenderSample everything{.tile_pixels = 1000, .sampled_pixels = 1000, .sampled_hits = 7};
  EXPECT_DOUBLE_EQ(scaling.cost(0.002, everything), 0.010 + 0.002 * 4);

  SynthTraceConfig c = tiny_config();
  c.rank_counts = {8};
  c.ray_sample = 4;
  const SynthTrace t = measure_synth_trace(c, nullptr);
  EXPECT_GT(t.background_fill, 0);
  for (const RankCosts& r : t.rank_counts[0].per_rank) {
    for (std::size_t i = 0; i < r.render_costs.size(); ++i) {
      if (r.triangles == 0) {
        EXPECT_EQ(r.render_costs[i], 0);
      }
      if (r.active_pixels[i] > 0) {
        EXPECT_GT(r.render_costs[i], 0);
      }
      // The span the compositor reads holds every active pixel.
      EXPECT_GE(r.written_pixels[i], r.active_pixels[i]);
      EXPECT_LE(r.written_pixels[i], std::int64_t(c.width) * c.height);
      EXPECT_GE(r.written_first[i], 0);
      EXPECT_LE(r.written_first[i] + r.written_pixels[i], std::int64_t(c.width) * c.height);
    }
  }
}

// Active pixels and triangles do not depend on timing or on how blocks are
// spread over workers.
TEST(MeasureSynthTrace, ActivePixelsAreDeterministic) {
  SynthTraceConfig c = tiny_config();
  c.rank_counts = {8};
  const SynthTrace a = measure_synth_trace(c, nullptr);
  c.threads = 1;
  const SynthTrace b = measure_synth_trace(c, nullptr);
  for (int p = 0; p < 8; ++p) {
    EXPECT_EQ(a.rank_counts[0].per_rank[p].active_pixels,
              b.rank_counts[0].per_rank[p].active_pixels);
    EXPECT_EQ(a.rank_counts[0].per_rank[p].triangles, b.rank_counts[0].per_rank[p].triangles);
  }
}

class TraceFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("synth_trace_test-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(TraceFile, WritesTheSchemaAtomicallyAndReplacesOnlyItsOwn) {
  SynthTraceConfig c = tiny_config();
  c.rank_counts = {8};
  const SynthTrace t = measure_synth_trace(c, nullptr);
  const fs::path out = dir_ / "trace.json";
  EXPECT_EQ(synth_trace_out_problem(out), "");
  write_synth_trace(out, synth_trace_json(t));
  // Nothing but the file itself is left in the directory.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
  std::ifstream in(out);
  const auto j = nlohmann::ordered_json::parse(in);
  EXPECT_EQ(j.begin().key(), "source");
  EXPECT_EQ(j["source"], "synth-trace");
  EXPECT_EQ(j["format"], 1);
  EXPECT_EQ(j["resolution"], "64x64");
  EXPECT_EQ(j["scale"], 4.0);
  EXPECT_GT(j["background_fill_seconds"].get<double>(), 0);
  EXPECT_EQ(j["ray_sample"], 1);
  EXPECT_EQ(j["cost_unit"], "single-thread seconds at the full resolution");
  ASSERT_EQ(j["rank_counts"].size(), 1u);
  EXPECT_EQ(j["rank_counts"][0]["per_rank"].size(), 8u);
  EXPECT_EQ(j["rank_counts"][0]["per_rank"][3]["render_costs"].get<std::vector<double>>(),
            t.rank_counts[0].per_rank[3].render_costs);
  EXPECT_EQ(j["rank_counts"][0]["render_sum_of_max_seconds"], t.rank_counts[0].sum_of_max());
  EXPECT_EQ(j["scaling_check"].size(), t.scaling_check.size());
  // Our own file may be replaced.
  EXPECT_EQ(synth_trace_out_problem(out), "");
  write_synth_trace(out, synth_trace_json(t));

  // Anything else is refused, and left as it was.
  const fs::path foreign = dir_ / "foreign.json";
  std::ofstream(foreign) << R"({"source": "render", "program": "cinesched"})";
  EXPECT_NE(synth_trace_out_problem(foreign).find("not a synth-trace file"), std::string::npos);
  EXPECT_THROW(write_synth_trace(foreign, synth_trace_json(t)), std::runtime_error);
  std::ifstream back(foreign);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(back), {}),
            R"({"source": "render", "program": "cinesched"})");
  const fs::path text = dir_ / "notes.txt";
  std::ofstream(text) << "not json";
  EXPECT_NE(synth_trace_out_problem(text), "");
  EXPECT_NE(synth_trace_out_problem(dir_).find("is a directory"), std::string::npos);
  EXPECT_NE(synth_trace_out_problem(dir_ / "missing" / "t.json").find("does not exist"),
            std::string::npos);
  fs::create_symlink(out, dir_ / "link.json");
  EXPECT_NE(synth_trace_out_problem(dir_ / "link.json").find("symbolic link"), std::string::npos);
}

}  // namespace
}  // namespace cinesched
