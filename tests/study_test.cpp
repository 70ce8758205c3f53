// The study's config, its results file and its tables (study/study*.hpp);
// the end-to-end runs are tests/study_cli_test.sh.
#include <gtest/gtest.h>

#include <map>

#include <cmath>
#include <filesystem>

#include "study/study.hpp"
#include "study/study_config.hpp"
#include "study/study_tables.hpp"

namespace cinesched {
namespace {

std::string error_of(const nlohmann::json& config) {
  try {
    parse_study_config(config, "c.json");
  } catch (const StudyConfigError& e) {
    return e.what();
  }
  return "no error";
}

// Section 4.2 of the paper: 480 tests in phase 1 and 72 in phase 2.
TEST(StudyConfig, ThePaperConfigIsThePapers552Tests) {
  const StudyConfig paper = builtin_study_config("paper");
  ASSERT_EQ(paper.phases.size(), 2u);
  std::size_t cells[2] = {0, 0};
  for (const StudyConfiguration& c : study_configurations(paper, 1)) {
    EXPECT_FALSE(c.measured);  // nothing of it runs on one rank
    EXPECT_EQ(c.resolution, "1024x1024");
    cells[c.phase == &paper.phases[0] ? 0 : 1] += c.phase->policies.size();
  }
  EXPECT_EQ(cells[0], 480u);
  EXPECT_EQ(cells[1], 72u);
  EXPECT_EQ(paper.phases[1].ranks,
            (std::vector<int>{512, 729, 1000, 1331, 1728, 2197, 2744, 3375, 4096}));
}

TEST(StudyConfig, CellsAtTheLaunchedRankCountAreMeasuredAndListedFirst) {
  const StudyConfig quick = builtin_study_config("quick");
  const auto all = study_configurations(quick, 2);
  ASSERT_FALSE(all.empty());
  EXPECT_TRUE(all.front().measured);
  EXPECT_EQ(all.front().ranks, 2);
  int measured = 0;
  for (const auto& c : all) measured += c.measured;
  EXPECT_EQ(measured, 4 * 2 * 2 * 2);  // workloads x cameras x types x image counts
}

TEST(StudyConfig, PhasesInheritTheTopLevelAndOverrideIt) {
  const StudyConfig c = parse_study_config(
      {{"workloads", {"slice"}},
       {"images", {7}},
       {"phases", {{{"name", "a"}}, {{"name", "b"}, {"images", {3, 4}}, {"ranks", "8..27"}}}}},
      "c.json");
  ASSERT_EQ(c.phases.size(), 2u);
  EXPECT_EQ(c.phases[0].workloads, std::vector<std::string>{"slice"});
  EXPECT_EQ(c.phases[0].images, std::vector<int>{7});
  EXPECT_EQ(c.phases[1].images, (std::vector<int>{3, 4}));
  EXPECT_EQ(c.phases[1].ranks, (std::vector<int>{8, 27}));
  EXPECT_EQ(c.phases[0].policies.front(), "traditional");
}

TEST(StudyConfig, BadFieldsAreNamedWithWhatIsAllowed) {
  EXPECT_NE(error_of({{"phases", {{{"camera", {"cinema"}}}}}})
                .find("c.json: phases[0].camera: unknown key (allowed: "),
            std::string::npos);
  EXPECT_NE(error_of({{"cameras", {"cinema", "fisheye"}}}).find("cameras[1]: "), std::string::npos);
  EXPECT_NE(error_of({{"cameras", {"cinema", "fisheye"}}}).find("inverse-cinema"),
            std::string::npos);
  EXPECT_NE(error_of({{"policies", {"no-gather"}}}).find("policies: must list traditional"),
            std::string::npos);
  EXPECT_NE(error_of({{"images", {0}}}).find("images[0]: 0 is outside 1..100000"),
            std::string::npos);
  EXPECT_NE(
      error_of({{"ranks", "130..200"}}).find("ranks: range '130..200' contains no perfect cube"),
      std::string::npos);
  EXPECT_NE(error_of({{"ranks", {8, 8}}}).find("ranks[1]: rank count 8 is listed twice"),
            std::string::npos);
  EXPECT_NE(error_of({{"phases", {{{"ranks", {512}}, {"cells", 4}}}}}).find("phases[0].cells: "),
            std::string::npos);
  EXPECT_NE(error_of({{"budgets", {"lots"}}}).find("budgets[0]: "), std::string::npos);
  EXPECT_NE(
      error_of({{"phases", nlohmann::json::array()}}).find("phases: expected a non-empty list"),
      std::string::npos);
  EXPECT_NE(error_of({{"compositor", "fancy"}}).find("compositor: "), std::string::npos);
  EXPECT_NE(error_of({{"compositor", "fancy"}}).find("radix-k"), std::string::npos);
  EXPECT_NE(error_of({{"network", "infiniband"}}).find("network: "), std::string::npos);
  EXPECT_NE(error_of({{"network", {{"latency_seconds", 1e-6}}}})
                .find("c.json: network: missing 'message_seconds'"),
            std::string::npos);
  EXPECT_NE(error_of({{"network", 3}}).find("network: expected a preset (shared-memory, gemini"),
            std::string::npos);
  EXPECT_NE(error_of({{"measure_resolution", "big"}}).find("measure_resolution: 'big' is not WxH"),
            std::string::npos);
  EXPECT_NE(error_of({{"ray_sample", 3}}).find("ray_sample: expected 1, 2, 4, 8 or 16"),
            std::string::npos);
  EXPECT_NE(error_of({{"render_cost_scale", -1}}).find("render_cost_scale: expected a number > 0"),
            std::string::npos);
  EXPECT_THROW(builtin_study_config("huge"), StudyConfigError);
}

TEST(StudyConfig, ARecordedConfigReadsBackAsItself) {
  for (const char* name : {"quick", "paper"}) {
    const nlohmann::ordered_json recorded = study_config_json(builtin_study_config(name));
    EXPECT_EQ(study_config_json(parse_study_config(nlohmann::json(recorded), "config.json")),
              recorded)
        << name;
  }
}

TEST(StudyConfig, TheNetworkIsAPresetOrAMachineOfTheUsersOwn) {
  EXPECT_EQ(study_network(parse_study_config(nlohmann::json::object(), "c.json")).name, "cab");
  EXPECT_EQ(study_network(parse_study_config({{"network", "shared-memory"}}, "c.json")).name,
            "shared-memory");
  const nlohmann::json mine = {{"name", "mine"},
                               {"latency_seconds", 1e-6},
                               {"message_seconds", 2e-6},
                               {"bandwidth_bytes_per_second", 1e9},
                               {"composite_bytes_per_second", 3e9},
                               {"scan_pixels_per_second", 4e8},
                               {"node_bandwidth_bytes_per_second", 2e9}};
  const NetworkModel n = study_network(parse_study_config({{"network", mine}}, "c.json"));
  EXPECT_EQ(n.name, "mine");
  EXPECT_DOUBLE_EQ(n.message_seconds, 2e-6);
  EXPECT_DOUBLE_EQ(n.scan_pixels_per_second, 4e8);
  // A misspelt rate is refused, naming it, rather than left at a default.
  nlohmann::json typo = mine;
  typo.erase("scan_pixels_per_second");
  typo["scan_pixel_per_second"] = 4e8;
  try {
    parse_study_config({{"network", typo}}, "c.json");
    FAIL() << "a network with an unknown key was accepted";
  } catch (const StudyConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("c.json: network: unknown key 'scan_pixel_per_second'"),
              std::string::npos)
        << e.what();
  }
}

// --config: a regular file is a config; a built-in name is never hidden by
// a directory of that name (an --out of the same name), and any other
// directory is refused by name.
TEST(StudyConfig, ABuiltInNameIsNotHiddenByADirectory) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "study_test_cwd";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "quick");
  std::filesystem::create_directories(dir / "mine");
  const std::filesystem::path before = std::filesystem::current_path();
  std::filesystem::current_path(dir);
  EXPECT_EQ(load_study_config("quick").name, "quick");
  try {
    load_study_config("mine");
    ADD_FAILURE() << "a directory was taken for a config";
  } catch (const StudyConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("'mine' is not a regular file"), std::string::npos)
        << e.what();
  }
  std::filesystem::current_path(before);
  std::filesystem::remove_all(dir);
}

StudyRow row(const std::string& policy, const std::string& alg, double total) {
  StudyRow r{.phase = "p1",
             .mode = "simulated",
             .policy = policy,
             .paper_algorithm = alg,
             .workload = "balanced",
             .camera = "cinema",
             .image_type = "static",
             .images = 100,
             .resolution = "64x64",
             .ranks = 8,
             .budget = "unlimited",
             .cells = 64};
  r.total_seconds = total;
  r.render_seconds = total / 2;
  r.composite_seconds = total / 4;
  r.render_sum_of_max_seconds = 3;
  r.render_max_of_sum_seconds = 2;
  r.speedup_over_traditional = 4.0 / total;
  r.network = "gemini";
  return r;
}

TEST(StudyResults, ACsvLineReadsBackAsTheRowItWasAndABadOneIsNamed) {
  const StudyRow r = row("no-gather", "A4", 2);
  const std::string text = study_csv_header() + "\n" + study_csv_line(r) + "\n";
  const std::vector<StudyRow> back = read_study_csv(text, "results.csv");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].key(), r.key());
  EXPECT_DOUBLE_EQ(back[0].speedup_over_traditional, 2);
  EXPECT_EQ(study_csv_line(back[0]), study_csv_line(r));
  try {
    read_study_csv(text + "p1,measured,x\n", "results.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("results.csv: line 3: 3 fields"), std::string::npos);
  }
  EXPECT_THROW(read_study_csv("a,b\n", "results.csv"), std::invalid_argument);
}

TEST(StudyTables, SpearmanRanksWithTies) {
  EXPECT_DOUBLE_EQ(spearman_rho({1, 2, 3, 4}, {10, 20, 30, 40}), 1);
  EXPECT_DOUBLE_EQ(spearman_rho({1, 2, 3, 4}, {4, 3, 2, 1}), -1);
  // Ties take their mean rank: (1.5, 1.5, 3) against (1, 2, 3).
  EXPECT_NEAR(spearman_rho({5, 5, 7}, {1, 2, 3}), 0.8660254037844386, 1e-12);
  EXPECT_TRUE(std::isnan(spearman_rho({1, 2}, {1, 2})));
}

TEST(StudyTables, EachFigureIsOursBesideThePapers) {
  StudyConfig config = parse_study_config({{"phases", {{{"name", "p1"}}}}}, "c.json");
  const std::vector<StudyRow> rows = {row("traditional", "A1", 4),
                                      row("render-then-composite", "A2", 2),
                                      row("no-gather", "A4", 1)};
  const StudyTables t = study_tables(rows, config);
  ASSERT_GE(t.tables.size(), 4u);
  // Figure 1: static A2 is 2.0x here and 2.0x in the paper.
  const StudyTable& fig1 = t.tables[0];
  EXPECT_EQ(fig1.name, "figure1");
  ASSERT_EQ(fig1.rows.size(), 2u);
  EXPECT_EQ(fig1.rows[0], (std::vector<std::string>{"static", "2", "1", "2.00", "2.00", "1.00"}));
  EXPECT_EQ(fig1.rows[1], (std::vector<std::string>{"static", "4", "1", "4.00", "2.80", "1.43"}));
  // Figure 2 at 100 images: balanced, static, A4, cinema is 1.8 in the paper.
  const StudyTable& fig2 = t.tables[1];
  ASSERT_EQ(fig2.rows.size(), 2u);
  EXPECT_EQ(fig2.rows[1], (std::vector<std::string>{"balanced", "static", "4", "cinema", "4.00",
                                                    "1.80", "2.22"}));
  // Figure 4: 3 s of per-image slowest renders over 2 s of the slowest rank's.
  const StudyTable& fig4 = t.tables[2];
  ASSERT_EQ(fig4.rows.size(), 1u);
  EXPECT_EQ(fig4.rows[0],
            (std::vector<std::string>{"balanced", "cinema", "100", "1.50", "1.61", "0.93"}));
  EXPECT_NE(fig1.markdown().find("| static | 2 | 1 | 2.00 | 2.00 | 1.00 |"), std::string::npos);
  EXPECT_EQ(fig1.csv().substr(0, 45), "image_type,algorithm,cells,ours,paper,ratio\ns");
}

// The paper's workloads (docs/paper/paper_workloads_share_of_ranks.csv):
// geometry on 224 of 512 ranks imbalanced, on every rank balanced.
TEST(StudyTables, TheWorkloadsBesideThePapersShareOfRanks) {
  StudyConfig config = parse_study_config({{"phases", {{{"name", "p1"}}}}}, "c.json");
  std::vector<StudyRow> rows = {row("traditional", "A1", 4), row("traditional", "A1", 4),
                                row("traditional", "A1", 4)};
  rows[0].ranks = rows[1].ranks = 512;
  rows[1].workload = "imbalanced";
  const StudyTables t = study_tables(rows, config);
  const StudyTable* workloads = nullptr;
  for (const StudyTable& table : t.tables) {
    if (table.name == "workloads") workloads = &table;
  }
  ASSERT_NE(workloads, nullptr);
  std::map<std::pair<std::string, std::string>, std::string> paper;
  for (const auto& r : workloads->rows) paper[{r[0], r[1]}] = r[4];
  auto share = [&](const char* workload, const char* ranks) { return paper[{workload, ranks}]; };
  EXPECT_EQ(share("balanced", "512"), "1.00");
  EXPECT_EQ(share("imbalanced", "512"), "0.44");
  EXPECT_NE(share("balanced", "8"), "1.00") << "the paper states no share at 8 ranks";
}

}  // namespace
}  // namespace cinesched
