// Replay's input: the three file kinds read alike, and every malformed one is
// refused with its position, never a crash.
#include "tasks/measured_run.hpp"

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <new>
#include <random>
#include <thread>

#include "tasks/input_file.hpp"

namespace cinesched {
namespace {

using nlohmann::json;

json summary() {
  json s = {{"policy", "traditional"},
            {"ranks", 2},
            {"images", 2},
            {"image_type", "static"},
            {"width", 16},
            {"height", 8},
            {"workload", "imbalanced"},
            {"camera", "cinema"},
            {"cells", 8},
            {"compositor", "direct-send"},
            {"threads_per_rank", 1},
            {"images_written", true}};
  s["per_rank"] = {{{"rank", 0},
                    {"render_costs", {0.1, 0.2}},
                    {"active_pixels", {10, 20}},
                    {"composite_seconds", 0.05},
                    {"write_seconds", 0.3}},
                   {{"rank", 1},
                    {"render_costs", {0.3, 0.4}},
                    {"active_pixels", {0, 128}},
                    {"composite_seconds", 0.02},
                    {"write_seconds", 0.0}}};
  return s;
}

json event(const char* kind, const char* name, int rank, double ts, double dur,
           std::vector<int> args) {
  return {{"name", name}, {"cat", kind}, {"ph", "X"},         {"ts", ts},
          {"dur", dur},   {"pid", rank}, {"tid", "worker 0"}, {"args", {{"args", args}}}};
}

json trace() {
  json t;
  t["cinesched"] = summary();
  t["traceEvents"] = {event("render", "R(0,0)", 0, 0, 1e5, {0}),
                      event("render", "R(1,0)", 1, 0, 3e5, {0}),
                      event("composite", "C(0)", 0, 1e5, 2.5e5, {0, 0}),
                      event("composite", "C(0)", 1, 3e5, 0.6e5, {0, 0}),
                      event("render", "R(0,1)", 0, 1e5, 2e5, {1}),
                      event("render", "R(1,1)", 1, 4e5, 4e5, {1}),
                      event("write", "W(0)", 0, 4e5, 1e5, {0}),
                      {{"name", "reserved bytes"}, {"ph", "C"}, {"ts", 0}, {"pid", 0}}};
  return t;
}

std::string error_of_text(const std::string& text) {
  try {
    parse_measured_run(text, "f.json", std::nullopt);
  } catch (const MeasuredRunError& e) {
    return e.what();
  }
  return {};
}

std::string error_of(const json& j, std::optional<int> ranks = std::nullopt) {
  try {
    parse_measured_run(j.dump(), "f.json", ranks);
  } catch (const MeasuredRunError& e) {
    return e.what();
  }
  return {};
}

TEST(MeasuredRun, ReadsARunJson) {
  MeasuredRun run = parse_measured_run(summary().dump(), "run.json", std::nullopt);
  EXPECT_EQ(run.source, "run.json");
  EXPECT_EQ(run.ranks, 2);
  EXPECT_DOUBLE_EQ(run.r(1, 1), 0.4);
  EXPECT_DOUBLE_EQ(run.active_pixels[3], 128);
  EXPECT_DOUBLE_EQ(run.write_seconds_per_image, 0.15);  // 0.3 s for 2 images
  EXPECT_DOUBLE_EQ(run.composite_busy_seconds, 0.02);   // the rank that waited least
}

TEST(MeasuredRun, ReadsATraceWithoutTheWaitsOfItsCollectives) {
  MeasuredRun run = parse_measured_run(trace().dump(), "t.json", std::nullopt);
  EXPECT_EQ(run.source, "trace");
  EXPECT_DOUBLE_EQ(run.r(1, 0), 0.3);
  ASSERT_EQ(run.collectives.size(), 1u);
  // rank 0 entered at 0.1 s and waited; the last arrival was 0.3 s, the last end 0.36 s
  EXPECT_NEAR(run.collectives[0].work_seconds, 0.06, 1e-12);
  EXPECT_DOUBLE_EQ(run.write_seconds_per_image, 0.1);
}

// With one core per rank, time shared with another local task counts half,
// with a running collective 1 / (1 + kCollectiveCoreShare), and with one
// that polls while it waits for its last rank 1 / (1 + kCollectiveWaitShare):
// R(0,1) [0.1, 0.3] runs beside C(0), which rank 0 entered at 0.1 and waits
// in until rank 1 arrives at 0.3, and shares [0.25, 0.3] with W(0)
// [0.25, 0.35] too; W(0) then shares [0.3, 0.35] with C(0) running.
TEST(MeasuredRun, ATracesLocalTasksKeepTheirWorkNotTheirTimeOnASharedCore) {
  json t = trace();
  t["cinesched"]["cores_per_rank"] = 1;
  t["traceEvents"][6] = event("write", "W(0)", 0, 2.5e5, 1e5, {0});
  MeasuredRun run = parse_measured_run(t.dump(), "t.json", std::nullopt);
  const double wait = kCollectiveWaitShare;
  EXPECT_NEAR(run.r(0, 1), 0.15 / (1 + wait) + 0.05 / (2 + wait), 1e-12);
  EXPECT_NEAR(run.write_seconds_per_image, 0.05 / (2 + wait) + 0.05 / (1 + kCollectiveCoreShare),
              1e-12);
  EXPECT_NEAR(run.r(1, 1), 0.4, 1e-12);  // alone on its core
}

// A collective's work is taken out of a shared core as a local task's is:
// C(0) on rank 1 [0.3, 0.36] runs alone to 0.33 and then beside R(1,1), at
// 1 / (1 + kCollectiveCoreShare) of full speed; rank 0's part is less.
TEST(MeasuredRun, ATracesCollectivesKeepTheirWorkNotTheirTimeOnASharedCore) {
  json t = trace();
  t["cinesched"]["cores_per_rank"] = 1;
  t["traceEvents"][5] = event("render", "R(1,1)", 1, 3.3e5, 4e5, {1});
  MeasuredRun run = parse_measured_run(t.dump(), "t.json", std::nullopt);
  ASSERT_EQ(run.collectives.size(), 1u);
  EXPECT_NEAR(run.collectives[0].work_seconds, 0.03 + 0.03 / (1 + kCollectiveCoreShare), 1e-12);
  EXPECT_NEAR(run.r(1, 1), 0.37 + 0.03 / (1 + kCollectiveCoreShare), 1e-12);
}

// In place, a composite is CPU work on each rank's thread: with thread CPU
// times its work is at most the least of its ranks' (C(0) from the last
// arrival lasts 0.06 s of wall; its ranks took 0.05 and 0.02 s of CPU). On
// the message path the wall time stays.
TEST(MeasuredRun, AnInPlaceCompositeCostsItsRanksLeastThreadCpuTime) {
  json t = trace();
  for (json& e : t["traceEvents"]) {
    if (e["ph"] == "X") e["tdur"] = e["dur"];
  }
  t["traceEvents"][2]["tdur"] = 0.5e5;
  t["traceEvents"][3]["tdur"] = 0.2e5;
  EXPECT_NEAR(parse_measured_run(t.dump(), "t.json", std::nullopt).collectives.at(0).work_seconds,
              0.06, 1e-12);
  t["cinesched"]["composite_transport"] = "shared";
  EXPECT_NEAR(parse_measured_run(t.dump(), "t.json", std::nullopt).collectives.at(0).work_seconds,
              0.02, 1e-12);
}

// With every task's thread CPU time (tdur), the share of a core a collective
// takes is measured on the run: C(0) ran beside R(1,1) on rank 1 from the
// last arrival (0.3 s) to its end (0.36 s) and took 0.012 s of CPU there,
// 0.2 of that time; rank 0's part, with no local task beside it after 0.3 s,
// does not count. It is reported, and the model keeps kCollectiveCoreShare.
// Rank 0's part waited 0.2 s of its 0.25 for rank 1, all of it beside
// R(0,1): its 0.04 s of CPU over its 0.25 s is the waits' share, reported
// beside kCollectiveWaitShare. With one worker, a render costs its CPU time.
// The same CPU times tell what other processes took from the run.
TEST(MeasuredRun, ATraceWithThreadCpuTimesMeasuresTheCoreShareOfItsCollectives) {
  json t = trace();
  t["cinesched"]["cores_per_rank"] = 1;
  t["traceEvents"][5] = event("render", "R(1,1)", 1, 3e5, 4e5, {1});
  for (json& e : t["traceEvents"]) {
    if (e["ph"] == "X") e["tdur"] = e["dur"];  // locals ran all their time
  }
  t["traceEvents"][2]["tdur"] = 4e4;  // rank 0's C(0): alone after the arrival
  t["traceEvents"][3]["tdur"] = 1.2e4;
  MeasuredRun run = parse_measured_run(t.dump(), "t.json", std::nullopt);
  EXPECT_NEAR(run.measured_collective_core_share, 0.2, 1e-12);
  EXPECT_EQ(run.measured_collective_core_share_samples, 1);
  EXPECT_EQ(run.collective_core_share, kCollectiveCoreShare);
  const std::string source = run.collective_core_share_source();
  EXPECT_EQ(source.rfind("assumed: 0.5", 0), 0u) << source;
  EXPECT_NE(source.find("measured 0.2 "), std::string::npos) << source;
  EXPECT_NEAR(run.measured_collective_wait_share, 0.16, 1e-12);
  EXPECT_EQ(run.measured_collective_wait_share_samples, 1);
  EXPECT_EQ(run.collective_wait_share, kCollectiveWaitShare);
  const std::string wait_source = run.collective_wait_share_source();
  EXPECT_EQ(wait_source.rfind("assumed: 0.14", 0), 0u) << wait_source;
  EXPECT_NE(wait_source.find("took 0.16 "), std::string::npos) << wait_source;
  // R(1,1) [0.3, 0.7] shared [0.3, 0.36] with C(0) and ran all its time.
  EXPECT_NEAR(run.r(1, 1), 0.4, 1e-12);

  EXPECT_EQ(run.lost_to_other_processes, 0);  // every render ran all its time

  // R(1,1) ran 0.2 s of its 0.4: 0.188 s more than rank 1's communication
  // thread took (0.012 s) went to something else, of the run's 0.7 s.
  t["traceEvents"][5]["tdur"] = 2e5;
  run = parse_measured_run(t.dump(), "t.json", std::nullopt);
  EXPECT_NEAR(run.lost_to_other_processes, 0.188 / 0.7, 1e-12);
  EXPECT_NEAR(run.r(1, 1), 0.2, 1e-12);  // what it did, not what it waited

  // One event without its CPU time: nothing is measured.
  t["traceEvents"][0].erase("tdur");
  run = parse_measured_run(t.dump(), "t.json", std::nullopt);
  EXPECT_EQ(run.measured_collective_core_share_samples, 0);
  EXPECT_NE(run.collective_core_share_source().find("measures none"), std::string::npos);
  EXPECT_EQ(run.measured_collective_wait_share_samples, 0);
  EXPECT_LT(run.lost_to_other_processes, 0);
  // and renders are costed by their time, taken out (R(1,1) beside C(0)).
  EXPECT_NEAR(run.r(1, 1), 0.34 + 0.06 / (1 + kCollectiveCoreShare), 1e-12);

  // A negative CPU time is refused, naming the field.
  t["traceEvents"][3]["tdur"] = -1;
  try {
    parse_measured_run(t.dump(), "t.json", std::nullopt);
    ADD_FAILURE() << "a negative tdur was accepted";
  } catch (const MeasuredRunError& e) {
    EXPECT_NE(std::string(e.what()).find("traceEvents[3].tdur"), std::string::npos) << e.what();
  }
}

TEST(MeasuredRun, NamesThePositionOfWhatIsWrong) {
  const std::string text = trace().dump();
  try {
    parse_measured_run(text.substr(0, 100), "t.json", std::nullopt);
    FAIL();
  } catch (const MeasuredRunError& e) {
    EXPECT_NE(std::string(e.what()).find("t.json: byte "), std::string::npos) << e.what();
  }
  json t = trace();
  t["traceEvents"][1]["dur"] = -5;
  EXPECT_NE(error_of(t).find("traceEvents[1].dur: -5 is negative"), std::string::npos);
  t = trace();
  t["traceEvents"][2]["cat"] = "teleport";
  EXPECT_NE(error_of(t).find("traceEvents[2].cat: unknown task kind 'teleport'"),
            std::string::npos);
  t = trace();
  t["traceEvents"][3]["pid"] = 5;
  EXPECT_NE(error_of(t).find("traceEvents[3].pid: 5 is outside 0..1"), std::string::npos);
  t = trace();
  t["traceEvents"].erase(5);
  EXPECT_NE(error_of(t).find("no render of image 1 on rank 1"), std::string::npos);
  json s = summary();
  s["per_rank"][1]["rank"] = 0;
  EXPECT_NE(error_of(s).find("per_rank[1].rank: rank 0 appears twice"), std::string::npos);
  s = summary();
  s["per_rank"][0]["render_costs"][1] = "fast";
  EXPECT_NE(error_of(s).find("per_rank[0].render_costs[1]: expected a number"), std::string::npos);
  s = summary();
  s["image_type"] = "hdr";
  EXPECT_NE(error_of(s).find("image_type: 'hdr' (allowed: static, explorable)"), std::string::npos);
  EXPECT_NE(error_of(summary(), 512).find("recorded on 2 ranks, not 512"), std::string::npos);
  EXPECT_NE(error_of(json{{"a", 1}}).find("neither a trace"), std::string::npos);
  // Beyond int64 the value is named as written, not wrapped to -1.
  s = summary();
  s["ranks"] = std::uint64_t(18446744073709551615u);
  EXPECT_NE(error_of(s).find("ranks: 18446744073709551615 is outside 1..1048576"),
            std::string::npos)
      << error_of(s);
}

TEST(MeasuredRun, ASynthTraceIsChosenByRankCount) {
  json s = summary();
  json file = {{"source", "synth-trace"}, {"format", 1}};
  for (const char* key : {"workload", "camera", "images", "image_type", "width", "height", "cells"})
    file[key] = s[key];
  file["rank_counts"] = {{{"ranks", 2}, {"per_rank", s["per_rank"]}},
                         {{"ranks", 3}, {"per_rank", json::array()}}};
  EXPECT_NE(error_of(file).find("holds rank counts 2, 3: choose one with --ranks"),
            std::string::npos);
  EXPECT_NE(error_of(file, 8).find("no costs for 8 ranks (it holds 2, 3)"), std::string::npos);
  EXPECT_NE(error_of(file, 3).find("rank_counts[1].per_rank: 0 entries, expected 3"),
            std::string::npos);
  MeasuredRun run = parse_measured_run(file.dump(), "s.json", 2);
  EXPECT_EQ(run.source, "synth-trace");
  EXPECT_EQ(run.write_seconds_per_image, 0);
}

// Negative, non-finite and duplicate entries are refused with their position.
// Written spans are optional: without them every pixel counts as written (as
// every pixel was, before renders wrote only their footprints); a rank
// without them beside one with them is taken as having written every pixel.
// How the recorded composites moved pixels: "auto" as the run resolved it
// (in place where no byte was sent, never under a budget), a file from
// before the key as messages, a bad value refused naming the field.
TEST(MeasuredRun, TheCompositeTransportIsTheOneThatRan) {
  auto transport_of = [](const json& s) {
    const MeasuredRun run = parse_measured_run(s.dump(), "run.json", std::nullopt);
    EXPECT_EQ(run.composite_transport, std::string(to_string(run.job.compositor.transport)));
    return run.composite_transport;
  };
  json s = summary();
  EXPECT_EQ(transport_of(s), "messages");
  EXPECT_EQ(parse_measured_run(s.dump(), "run.json", std::nullopt).requested_composite_transport,
            "");
  s["composite_transport"] = "auto";
  s["per_rank"][0]["bytes_sent"] = 0;
  s["per_rank"][1]["bytes_sent"] = 0;
  EXPECT_EQ(transport_of(s), "shared");
  EXPECT_EQ(parse_measured_run(s.dump(), "run.json", std::nullopt).requested_composite_transport,
            "auto");
  s["per_rank"][1]["bytes_sent"] = 4096;
  EXPECT_EQ(transport_of(s), "messages");
  s["per_rank"][1]["bytes_sent"] = 0;
  s["budget_bytes"] = 1 << 20;
  EXPECT_EQ(transport_of(s), "messages");
  s["composite_transport"] = "shared";
  EXPECT_EQ(transport_of(s), "shared");
  s["composite_transport"] = "pipes";
  EXPECT_NE(error_of(s).find("composite_transport"), std::string::npos) << error_of(s);
  s["composite_transport"] = "auto";
  s["per_rank"][1]["bytes_sent"] = -1;
  EXPECT_NE(error_of(s).find("per_rank[1].bytes_sent"), std::string::npos) << error_of(s);
}

// What a run records its composites took wins over the inference: a run
// under auto whose composites fell back to messages although it sent no
// byte (one rank), or went in place although a rank sent bytes, is
// modelled as recorded; "mixed" as most of its composite calls ran (gathers
// only where it made no composite call); the record and its calls must
// agree, and bad values are refused naming the field.
TEST(MeasuredRun, TheRecordedCompositeTransportWinsOverTheInference) {
  const auto read = [](const json& s) {
    return parse_measured_run(s.dump(), "run.json", std::nullopt);
  };
  json s = summary();
  s["composite_transport"] = "auto";
  s["per_rank"][0]["bytes_sent"] = 0;
  s["per_rank"][1]["bytes_sent"] = 0;
  EXPECT_EQ(read(s).composite_transport, "shared");
  EXPECT_EQ(read(s).composite_transport_basis, "inferred");
  s["composite_transport_used"] = "messages";
  EXPECT_EQ(read(s).composite_transport, "messages");
  EXPECT_EQ(read(s).job.compositor.transport, CompositeTransport::messages);
  EXPECT_EQ(read(s).composite_transport_basis, "recorded");
  EXPECT_EQ(read(s).recorded_composite_transport_used, "messages");
  s["per_rank"][1]["bytes_sent"] = 4096;
  s["composite_transport_used"] = "shared";
  EXPECT_EQ(read(s).composite_transport, "shared");
  s["composite_transport_used"] = "mixed";
  s["composite_transport_calls"] = {{"composites_in_place", 3},
                                    {"composites_as_messages", 1},
                                    {"gathers_in_place", 0},
                                    {"gathers_as_messages", 2}};
  EXPECT_EQ(read(s).composite_transport, "shared");
  EXPECT_EQ(read(s).composite_calls, (CompositeCalls{.composites_in_place = 3,
                                                     .composites_as_messages = 1,
                                                     .gathers_in_place = 0,
                                                     .gathers_as_messages = 2}));
  s["composite_transport_calls"]["composites_as_messages"] = 3;  // a tie: messages
  EXPECT_EQ(read(s).composite_transport, "messages");
  s["composite_transport_calls"] = {{"composites_in_place", 0},
                                    {"composites_as_messages", 0},
                                    {"gathers_in_place", 2},
                                    {"gathers_as_messages", 1}};
  EXPECT_EQ(read(s).composite_transport, "shared");
  s["composite_transport_used"] = "shared";
  EXPECT_NE(error_of(s).find("composite_transport_used: 'shared', but composite_transport_calls "
                             "say 'mixed'"),
            std::string::npos)
      << error_of(s);
  s["composite_transport_used"] = "sometimes";
  EXPECT_NE(error_of(s).find("composite_transport_used: 'sometimes' (allowed: shared, messages, "
                             "mixed, none)"),
            std::string::npos)
      << error_of(s);
  s["composite_transport_used"] = "mixed";
  s["composite_transport_calls"]["gathers_in_place"] = -1;
  EXPECT_NE(error_of(s).find("composite_transport_calls.gathers_in_place"), std::string::npos)
      << error_of(s);
  s["composite_transport_calls"].erase("gathers_in_place");
  EXPECT_NE(error_of(s).find("composite_transport_calls: missing 'gathers_in_place'"),
            std::string::npos)
      << error_of(s);
  // messages or shared asked for never fall back: as asked, without a record.
  json asked = summary();
  asked["composite_transport"] = "shared";
  EXPECT_EQ(read(asked).composite_transport_basis, "asked");
  EXPECT_EQ(read(summary()).composite_transport_basis, "assumed");
}

TEST(MeasuredRun, CompositeCallsSayWhatRan) {
  EXPECT_EQ(CompositeCalls{}.used(), "none");
  EXPECT_EQ(CompositeCalls{}.modelled(), CompositeTransport::messages);
  EXPECT_EQ((CompositeCalls{.composites_in_place = 2, .gathers_in_place = 1}).used(), "shared");
  EXPECT_EQ((CompositeCalls{.composites_as_messages = 2}).used(), "messages");
  EXPECT_EQ((CompositeCalls{.composites_in_place = 2, .gathers_as_messages = 1}).used(), "mixed");
  EXPECT_EQ((CompositeCalls{.composites_in_place = 2, .gathers_as_messages = 1}).modelled(),
            CompositeTransport::shared);
}

TEST(MeasuredRun, WrittenSpansAreReadWhereRecorded) {
  EXPECT_TRUE(
      parse_measured_run(summary().dump(), "run.json", std::nullopt).written_pixels.empty());
  json s = summary();
  s["per_rank"][1]["written_pixels"] = {0, 128};
  const MeasuredRun run = parse_measured_run(s.dump(), "run.json", std::nullopt);
  EXPECT_EQ(run.written_pixels, (std::vector<double>{128, 128, 0, 128}));
  s["per_rank"][1]["written_pixels"] = {0, 129};
  EXPECT_NE(error_of(s).find("per_rank[1].written_pixels[1]: more than the image's pixels"),
            std::string::npos)
      << error_of(s);
  s["per_rank"][1]["written_pixels"] = {0, 100};
  EXPECT_NE(error_of(s).find("per_rank[1].written_pixels[1]: fewer than its active pixels"),
            std::string::npos)
      << error_of(s);
  s["per_rank"][1]["written_pixels"] = {0};
  EXPECT_NE(error_of(s).find("per_rank[1].written_pixels"), std::string::npos) << error_of(s);
}

// Drawn bands are optional too: not without the span, inside it, and a rank
// without them reads its written span.
TEST(MeasuredRun, DrawnBandsAreReadWhereRecorded) {
  json s = summary();
  s["per_rank"][0]["written_pixels"] = {64, 64};
  s["per_rank"][1]["written_pixels"] = {0, 128};
  EXPECT_TRUE(parse_measured_run(s.dump(), "run.json", std::nullopt).drawn_pixels.empty());
  s["per_rank"][0]["drawn_pixels"] = {32, 40};
  const MeasuredRun run = parse_measured_run(s.dump(), "run.json", std::nullopt);
  EXPECT_EQ(run.drawn_pixels, (std::vector<double>{32, 40, 0, 128}));
  s["per_rank"][0]["drawn_pixels"] = {32, 65};
  EXPECT_NE(error_of(s).find("per_rank[0].drawn_pixels[1]: more than its written span"),
            std::string::npos)
      << error_of(s);
  s["per_rank"][0]["drawn_pixels"] = {32, 19};
  EXPECT_NE(error_of(s).find("per_rank[0].drawn_pixels[1]: fewer than its active pixels"),
            std::string::npos)
      << error_of(s);
  json t = summary();
  t["per_rank"][0]["drawn_pixels"] = {10, 20};
  EXPECT_NE(error_of(t).find("per_rank[0].drawn_pixels: given without 'written_pixels'"),
            std::string::npos)
      << error_of(t);
}

// Where each span starts is optional as well, but not without the span, and
// not for some ranks with spans while others have it.
TEST(MeasuredRun, WhereSpansStartIsReadWhereRecorded) {
  json s = summary();
  s["per_rank"][1]["written_pixels"] = {0, 128};
  EXPECT_TRUE(parse_measured_run(s.dump(), "run.json", std::nullopt).written_first.empty());
  s["per_rank"][1]["written_first"] = {0, 5};
  EXPECT_NE(error_of(s).find("per_rank[1].written_first[1]: its span ends past"), std::string::npos)
      << error_of(s);
  s["per_rank"][1]["written_first"] = {128, 0};
  const MeasuredRun run = parse_measured_run(s.dump(), "run.json", std::nullopt);
  EXPECT_EQ(run.written_first, (std::vector<double>{0, 0, 128, 0}));
  s["per_rank"][0]["written_pixels"] = {128, 128};
  EXPECT_NE(error_of(s).find("per_rank[0]: missing 'written_first' (other ranks have it)"),
            std::string::npos)
      << error_of(s);
  s["per_rank"][0].erase("written_pixels");
  s["per_rank"][0]["written_first"] = {0, 0};
  EXPECT_NE(error_of(s).find("per_rank[0].written_first: given without 'written_pixels'"),
            std::string::npos)
      << error_of(s);
}

TEST(MeasuredRun, RefusesNegativeNonFiniteAndDuplicateEntries) {
  json s = summary();
  s["per_rank"][0]["render_costs"][1] = -0.5;
  EXPECT_NE(error_of(s).find("f.json: per_rank[0].render_costs[1]: -0.5 is negative or not finite"),
            std::string::npos)
      << error_of(s);
  s = summary();
  s["per_rank"][1]["active_pixels"][0] = -1;
  EXPECT_NE(error_of(s).find("per_rank[1].active_pixels[0]: -1 is negative"), std::string::npos);
  // JSON has no NaN: such a file is not JSON, and the byte is named.
  std::string text = summary().dump();
  text.replace(text.find("0.4"), 3, "NaN");
  try {
    parse_measured_run(text, "f.json", std::nullopt);
    ADD_FAILURE() << "NaN accepted";
  } catch (const MeasuredRunError& e) {
    EXPECT_NE(std::string(e.what()).find("f.json: byte "), std::string::npos) << e.what();
  }
  text = summary().dump();
  text.replace(text.find("0.4"), 3, "1e400");  // beyond a double
  try {
    parse_measured_run(text, "f.json", std::nullopt);
    ADD_FAILURE() << "1e400 accepted";
  } catch (const MeasuredRunError& e) {
    EXPECT_NE(std::string(e.what()).find("f.json: "), std::string::npos) << e.what();
  }
  s = summary();
  s["per_rank"][1]["rank"] = 0;
  EXPECT_NE(error_of(s).find("per_rank[1].rank: rank 0 appears twice"), std::string::npos);
}

// Whether `parse` ends without running out of `headroom` bytes of address
// space more than this process has now (in a child, whose limit ends with
// it): true if it returned or refused the file (MeasuredRunError), false if
// it ran out of memory; anything else ends the child with 2, also false.
template <class Parse>
bool fits_in(std::size_t headroom, const Parse& parse) {
  const pid_t child = fork();
  if (child == 0) {
    std::size_t pages = 0;
    std::ifstream("/proc/self/statm") >> pages;
    const rlim_t limit = rlim_t(pages) * rlim_t(sysconf(_SC_PAGE_SIZE)) + headroom;
    const rlimit r{limit, limit};
    setrlimit(RLIMIT_AS, &r);
    try {
      parse();
    } catch (const std::bad_alloc&) {
      _exit(1);
    } catch (const MeasuredRunError&) {
      _exit(0);
    } catch (...) {
      _exit(2);
    }
    _exit(0);
  }
  int status = 0;
  waitpid(child, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

// 4000 ranks of 100000 images claimed in 12 kB: refused within 256 MB, not
// after allocating the 3.2 GB the claim would take (a 49-byte file once
// cost every rank 640 MB).
TEST(MeasuredRun, ASmallFileCannotClaimItsWayIntoALargeAllocation) {
  json s = summary();
  s["ranks"] = 4000;
  s["images"] = 100000;
  s["per_rank"] = json::array();
  for (int r = 0; r < 4000; ++r) s["per_rank"].push_back(json::object());
  const std::string text = s.dump();
  ASSERT_LT(text.size(), 16000u);
  EXPECT_NE(error_of(s).find("per_rank[0]: missing 'render_costs'"), std::string::npos)
      << error_of(s);
  EXPECT_TRUE(fits_in(256u << 20, [&] { parse_measured_run(text, "f.json", std::nullopt); }));
  // The check itself can fail: the claim, honoured, does not fit.
  EXPECT_FALSE(fits_in(256u << 20, [] { std::vector<double>(std::size_t(4000) * 100000, 0.0); }));
}

// Replay and --costs read a file only if it can be one: a device, a
// directory or a file beyond the stated limit is refused before a byte is
// read (replay /dev/zero read until the out-of-memory killer came).
TEST(MeasuredRun, AFileThatCannotBeOneIsRefusedBeforeItIsRead) {
  auto error_reading = [](const std::filesystem::path& path) -> std::string {
    try {
      read_measured_run(path, std::nullopt);
    } catch (const MeasuredRunError& e) {
      return e.what();
    }
    return {};
  };
  EXPECT_EQ(error_reading("/dev/zero"), "'/dev/zero' is a device, not a file");
  const auto dir =
      std::filesystem::temp_directory_path() / ("measured_run_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  EXPECT_EQ(error_reading(dir), "'" + dir.string() + "' is a directory, not a file");
  // Sparse: its size is the claim, and nothing may be read of it.
  const auto large = dir / "large.json";
  std::ofstream(large).close();
  std::filesystem::resize_file(large, kMaxRecordedRunBytes + 1);
  EXPECT_NE(error_reading(large).find("holds 1.0 GiB (1073741825 bytes), more than the 1.0 GiB "
                                      "(1073741824 bytes) an input file of its kind may hold"),
            std::string::npos)
      << error_reading(large);
  // A pipe is read up to the limit: a valid file through one is read.
  const auto fifo = dir / "fifo.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] { std::ofstream(fifo) << summary().dump(); });
  EXPECT_EQ(read_measured_run(fifo, std::nullopt).ranks, 2);
  writer.join();
  std::filesystem::remove_all(dir);
}

// nlohmann keeps the last of two values of one key: a file that gives one
// twice is refused, naming the key and where.
TEST(MeasuredRun, AKeyGivenTwiceIsRefusedNamingIt) {
  std::string text = summary().dump();
  text.insert(text.find("\"cells\""), "\"cells\":64,");
  EXPECT_EQ(error_of_text(text), "f.json: the top level: the key 'cells' is given twice");
  std::string nested = summary().dump();
  const auto at = nested.find("\"render_costs\"", nested.find("\"rank\":1"));
  nested.insert(at, "\"render_costs\":[1,2],");
  EXPECT_EQ(error_of_text(nested), "f.json: per_rank[1]: the key 'render_costs' is given twice");
  // The same key in two objects is no duplicate.
  EXPECT_EQ(error_of_text(summary().dump()), "");
}

// A recorded time beyond a million seconds is refused: 1e308 replayed into
// totals of 310 digits.
TEST(MeasuredRun, AbsurdTimesAreRefusedNamingTheField) {
  json s = summary();
  s["per_rank"][0]["render_costs"][1] = 1e308;
  EXPECT_EQ(error_of(s),
            "f.json: per_rank[0].render_costs[1]: 1e+308 s is more than the 1e+06 s (11.6 days) "
            "a recorded time may be");
  s = summary();
  s["per_rank"][1]["write_seconds"] = 2e6;
  EXPECT_NE(error_of(s).find("per_rank[1].write_seconds: 2e+06 s is more than"), std::string::npos);
  json t = trace();
  t["traceEvents"][0]["dur"] = 1e13;  // microseconds
  EXPECT_NE(error_of(t).find("traceEvents[0].dur: 1e+07 s is more than"), std::string::npos);
  s = summary();
  s["per_rank"][0]["render_costs"][1] = kMaxRecordedSeconds;  // the limit itself is allowed
  EXPECT_EQ(error_of(s), "");
}

// A brief fuzz: random truncations and byte flips of valid files are either
// read or refused with MeasuredRunError, nothing else.
TEST(MeasuredRun, MangledFilesAreRefusedNeverCrash) {
  std::mt19937 random(12345);
  const std::string inputs[] = {trace().dump(), summary().dump()};
  int refused = 0;
  for (int round = 0; round < 4000; ++round) {
    std::string text = inputs[round % 2];
    if (round % 3 == 0) {
      text.resize(random() % text.size());
    } else {
      for (int k = 0; k < 1 + int(random() % 4); ++k) {
        text[random() % text.size()] = "0-9e.\"{}[],:x "[random() % 14];
      }
    }
    try {
      parse_measured_run(text, "fuzz", std::nullopt);
    } catch (const MeasuredRunError&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 2000);
}

}  // namespace
}  // namespace cinesched
