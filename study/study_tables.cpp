#include "study/study_tables.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "study/paper_reference.hpp"
#include "tasks/database_directory.hpp"

namespace cinesched {
namespace {

using Csv = std::vector<std::map<std::string, std::string>>;

Csv parse_csv(const char* text) {
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> header;
  Csv rows;
  auto split = [](const std::string& l) {
    std::vector<std::string> f;
    std::string item;
    std::istringstream s(l);
    while (std::getline(s, item, ',')) f.push_back(item);
    return f;
  };
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (header.empty()) {
      header = split(line);
      continue;
    }
    const std::vector<std::string> f = split(line);
    std::map<std::string, std::string> row;
    for (std::size_t k = 0; k < header.size() && k < f.size(); ++k) row[header[k]] = f[k];
    rows.push_back(std::move(row));
  }
  return rows;
}

// Algorithm number (1-4) of a row's policy, 0 if not one of the paper's.
int algorithm_of(const StudyRow& r) {
  if (r.paper_algorithm.size() == 2 && r.paper_algorithm[0] == 'A') {
    return r.paper_algorithm[1] - '0';
  }
  return 0;
}

// The paper's camera column names use '_'.
std::string column_of(const std::string& camera) {
  std::string c = camera;
  std::replace(c.begin(), c.end(), '-', '_');
  return c;
}

double mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

std::string num(double v, const char* format = "{:.2f}") {
  return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : std::string();
}

std::string ratio(double ours, double paper) {
  return std::isfinite(ours) && std::isfinite(paper) && paper != 0 ? num(ours / paper) : "";
}

double paper_value(const std::string& text) {
  if (text.empty()) return NAN;
  try {
    return std::stod(text);
  } catch (const std::exception&) {
    return NAN;
  }
}

double composite_over_render(const StudyRow& r) {
  return r.render_seconds > 0 ? (r.composite_seconds + r.gather_seconds) / r.render_seconds : NAN;
}

std::vector<double> ranks_of(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> rank(v.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) rank[order[k]] = 0.5 * double(i + j) + 1;
    i = j + 1;
  }
  return rank;
}

}  // namespace

double spearman_rho(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.size() < 3) return NAN;
  const std::vector<double> ra = ranks_of(a), rb = ranks_of(b);
  const double ma = mean(ra), mb = mean(rb);
  double num = 0, da = 0, db = 0;
  for (std::size_t k = 0; k < ra.size(); ++k) {
    num += (ra[k] - ma) * (rb[k] - mb);
    da += (ra[k] - ma) * (ra[k] - ma);
    db += (rb[k] - mb) * (rb[k] - mb);
  }
  return da > 0 && db > 0 ? num / std::sqrt(da * db) : NAN;
}

std::string StudyTable::csv() const {
  std::string out;
  for (std::size_t k = 0; k < columns.size(); ++k) out += (k ? "," : "") + columns[k];
  out += "\n";
  for (const auto& row : rows) {
    for (std::size_t k = 0; k < row.size(); ++k) out += (k ? "," : "") + row[k];
    out += "\n";
  }
  return out;
}

std::string StudyTable::markdown() const {
  std::string out = "**" + title + "**\n\n|";
  for (const auto& c : columns) out += " " + c + " |";
  out += "\n|";
  for (std::size_t k = 0; k < columns.size(); ++k) out += "---|";
  out += "\n";
  for (const auto& row : rows) {
    out += "|";
    for (const auto& v : row) out += " " + (v.empty() ? std::string("-") : v) + " |";
    out += "\n";
  }
  return out;
}

namespace {

// The rows Figures 1, 2 and 4 and Table 1 are made of: the first phase's
// (the paper's phase 1), and its largest image count.
struct FirstPhase {
  std::string name;
  std::vector<const StudyRow*> rows;
  int most_images = 0;
};

FirstPhase first_phase(const std::vector<StudyRow>& rows, const StudyConfig& config) {
  FirstPhase f{.name = config.phases.front().name};
  for (const StudyRow& r : rows) {
    if (r.phase == f.name) f.rows.push_back(&r);
  }
  for (const StudyRow* r : f.rows) f.most_images = std::max(f.most_images, r->images);
  return f;
}

// Figure 2's cells that have a paper value, in the table's order: what
// Spearman's rho and the differences are made of.
struct RankedCells {
  std::vector<double> ours, paper;
  std::vector<std::vector<std::string>> cells;  // workload, image_type, algorithm, camera
};

// What the other tables know of a Figure 2 cell: why it may rank apart.
struct CellReasons {
  std::map<std::pair<std::string, std::string>, double> render_speedup_at_most;  // ours
  std::map<std::pair<std::string, std::string>, double> paper_render_at_100;
  std::map<std::tuple<std::string, int, std::string>, double> composite_share;  // A1's
};

// Figure 1: mean speed-up per image type and algorithm.
StudyTable figure1(const FirstPhase& phase1) {
  StudyTable t{"figure1",
               "Figure 1: average speed-up over A1 per image type and algorithm (phase '" +
                   phase1.name + "')",
               {"image_type", "algorithm", "cells", "ours", "paper", "ratio"},
               {}};
  std::map<std::pair<std::string, int>, std::vector<double>> ours;
  for (const StudyRow* r : phase1.rows) {
    if (algorithm_of(*r) >= 2)
      ours[{r->image_type, algorithm_of(*r)}].push_back(r->speedup_over_traditional);
  }
  std::map<std::pair<std::string, int>, double> paper;
  for (auto& p : parse_csv(kPaperFigure1)) {
    paper[{p["image_type"], std::stoi(p["algorithm"])}] = paper_value(p["average_speedup"]);
  }
  for (const auto& [key, values] : ours) {
    const double o = mean(values);
    const double p = paper.contains(key) ? paper[key] : NAN;
    t.rows.push_back({key.first, std::to_string(key.second), std::to_string(values.size()), num(o),
                      num(p), ratio(o, p)});
  }
  return t;
}

// Figure 2: speed-ups at the most images, per workload, type, algorithm and camera.
StudyTable figure2(const FirstPhase& phase1, RankedCells& ranked) {
  StudyTable t{"figure2",
               fmt::format("Figure 2: speed-up over A1 at {} images per workload, image type, "
                           "algorithm and camera (phase '{}')",
                           phase1.most_images, phase1.name),
               {"workload", "image_type", "algorithm", "camera", "ours", "paper", "ratio"},
               {}};
  std::map<std::tuple<std::string, std::string, int, std::string>, std::vector<double>> ours;
  for (const StudyRow* r : phase1.rows) {
    if (algorithm_of(*r) >= 2 && r->images == phase1.most_images) {
      ours[{r->workload, r->image_type, algorithm_of(*r), r->camera}].push_back(
          r->speedup_over_traditional);
    }
  }
  const Csv paper = parse_csv(kPaperFigure2);
  for (const auto& [key, values] : ours) {
    const auto& [w, type, a, camera] = key;
    double p = NAN;
    for (auto row : paper) {
      if (row["workload"] == w && row["image_type"] == type && std::stoi(row["algorithm"]) == a) {
        p = paper_value(row[column_of(camera)]);
      }
    }
    const double o = mean(values);
    t.rows.push_back({w, type, std::to_string(a), camera, num(o), num(p), ratio(o, p)});
    if (std::isfinite(o) && std::isfinite(p)) {
      ranked.ours.push_back(o);
      ranked.paper.push_back(p);
      ranked.cells.push_back({w, type, std::to_string(a), camera});
    }
  }
  return t;
}

// Figure 4: render speed-up (A1's render time over A2-A4's) per image count.
StudyTable figure4(const FirstPhase& phase1, CellReasons& reasons) {
  StudyTable t{"figure4",
               "Figure 4: render speed-up of A2-A4 over A1 (sum of per-image slowest ranks over "
               "the slowest rank's sum), static images (phase '" +
                   phase1.name + "')",
               {"workload", "camera", "images", "ours", "paper", "ratio"},
               {}};
  std::map<std::tuple<std::string, std::string, int>, std::vector<double>> ours;
  for (const StudyRow* r : phase1.rows) {
    if (r->policy == "traditional" && r->image_type == "static" &&
        r->render_max_of_sum_seconds > 0) {
      ours[{r->workload, r->camera, r->images}].push_back(r->render_sum_of_max_seconds /
                                                          r->render_max_of_sum_seconds);
    }
  }
  const Csv paper = parse_csv(kPaperFigure4);
  for (auto row : paper) {
    reasons.paper_render_at_100[{row["workload"], row["camera"]}] = paper_value(row["images_100"]);
  }
  for (const auto& [key, values] : ours) {
    const auto& [w, camera, n] = key;
    double p = NAN;
    for (auto row : paper) {
      if (row["workload"] == w && row["camera"] == column_of(camera)) {
        p = paper_value(row[fmt::format("images_{}", n)]);
      }
    }
    const double o = mean(values);
    if (n == phase1.most_images) reasons.render_speedup_at_most[{w, camera}] = o;
    t.rows.push_back({w, camera, std::to_string(n), num(o), num(p), ratio(o, p)});
  }
  return t;
}

// Table 1: composite over render time, isosurface, the most images.
StudyTable table1(const FirstPhase& phase1, CellReasons& reasons) {
  StudyTable t{"table1",
               fmt::format("Table 1: composite (and gather) over render time, isosurface, {} "
                           "images (phase '{}')",
                           phase1.most_images, phase1.name),
               {"image_type", "algorithm", "camera", "ours", "paper", "ratio"},
               {}};
  // A1's, per workload too: the reasons of Figure 2's differences.
  for (const StudyRow* r : phase1.rows) {
    if (algorithm_of(*r) == 1 && r->images == phase1.most_images) {
      reasons.composite_share[{r->workload, 0, r->image_type + "/" + r->camera}] =
          composite_over_render(*r);
    }
  }
  const Csv paper = parse_csv(kPaperTable1);
  std::map<std::tuple<std::string, int, std::string>, std::vector<double>> iso;
  for (const StudyRow* r : phase1.rows) {
    if (algorithm_of(*r) >= 1 && r->images == phase1.most_images && r->workload == "isosurface") {
      iso[{r->image_type, algorithm_of(*r), r->camera}].push_back(composite_over_render(*r));
    }
  }
  for (const auto& [key, values] : iso) {
    const auto& [type, a, camera] = key;
    double p = NAN;
    for (auto row : paper) {
      if (row["image_type"] == type && std::stoi(row["algorithm"]) == a) {
        p = paper_value(row[column_of(camera)]);
      }
    }
    const double o = mean(values);
    t.rows.push_back({type, std::to_string(a), camera, num(o), num(p), ratio(o, p)});
  }
  return t;
}

// Table 2: speed-up and composite share per rank count of phase `last`.
StudyTable table2(const std::vector<StudyRow>& rows, const std::string& last) {
  StudyTable t{
      "table2",
      "Table 2: speed-up over A1 and composite/render ratio per rank count (phase '" + last + "')",
      {"algorithm", "image_type", "ranks", "ours_speedup", "paper_speedup", "ratio",
       "ours_composite_over_render", "paper_composite_over_render"},
      {}};
  std::map<std::tuple<int, std::string, int>, std::pair<std::vector<double>, std::vector<double>>>
      ours;
  for (const StudyRow& r : rows) {
    if (r.phase == last && algorithm_of(r) >= 1) {
      auto& [s, c] = ours[{algorithm_of(r), r.image_type, r.ranks}];
      s.push_back(r.speedup_over_traditional);
      c.push_back(composite_over_render(r));
    }
  }
  const Csv paper = parse_csv(kPaperTable2);
  for (const auto& [key, values] : ours) {
    const auto& [a, type, ranks] = key;
    double ps = NAN, pc = NAN;
    for (auto row : paper) {
      if (std::stoi(row["algorithm"]) == a && row["image_type"] == type &&
          std::stoi(row["ranks"]) == ranks) {
        ps = paper_value(row["speedup_over_alg1"]);
        pc = paper_value(row["composite_over_render_ratio"]);
      }
    }
    const double os = mean(values.first), oc = mean(values.second);
    t.rows.push_back({std::to_string(a), type, std::to_string(ranks), num(os), num(ps),
                      ratio(os, ps), num(oc), num(pc)});
  }
  return t;
}

// Each workload's imbalance at each rank count, beside what the paper
// states of its Lulesh workloads (balanced: 393,216 faces on every rank;
// imbalanced 25.1 million faces on 224 of 512 ranks).
StudyTable workloads_table(const std::vector<StudyRow>& rows) {
  StudyTable t{"workloads",
               "Workloads: largest over mean triangles per rank and the share of ranks with "
               "geometry, per rank count",
               {"workload", "ranks", "max_over_mean_triangles", "share_of_ranks_with_geometry",
                "paper_share"},
               {}};
  std::map<std::pair<std::string, int>, std::pair<double, double>> seen;
  for (const StudyRow& r : rows) {
    if (r.policy == "traditional") {
      seen[{r.workload, r.ranks}] = {r.max_over_mean_triangles, r.share_of_ranks_with_geometry};
    }
  }
  for (const auto& [key, v] : seen) {
    const auto& [w, ranks] = key;
    double paper = NAN;
    for (auto row : parse_csv(kPaperWorkloads)) {
      if (row["workload"] == w && std::stoi(row["ranks"]) == ranks) {
        paper = paper_value(row["share_of_ranks_with_geometry"]);
      }
    }
    t.rows.push_back({w, std::to_string(ranks), num(v.first), num(v.second), num(paper)});
  }
  return t;
}

// The Figure 2 cells ranked most differently from the paper's, with a reason.
StudyTable most_different(const RankedCells& ranked, CellReasons& reasons) {
  StudyTable t{"figure2_differences",
               "Figure 2 cells ranked most differently from the paper's",
               {"workload", "image_type", "algorithm", "camera", "ours", "paper", "our_rank",
                "paper_rank", "reason"},
               {}};
  if (ranked.ours.size() < 3) return t;
  const std::vector<double> ro = ranks_of(ranked.ours), rp = ranks_of(ranked.paper);
  std::vector<std::size_t> order(ro.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return std::abs(ro[a] - rp[a]) > std::abs(ro[b] - rp[b]);
  });
  for (std::size_t k = 0; k < std::min<std::size_t>(5, order.size()); ++k) {
    const std::size_t i = order[k];
    const auto& cell = ranked.cells[i];
    // The speed-up is the render gain and the composite share combined:
    // say which of the two sets this cell apart.
    const std::pair<std::string, std::string> wc{cell[0], cell[3]};
    const double our_render =
        reasons.render_speedup_at_most.contains(wc) ? reasons.render_speedup_at_most[wc] : NAN;
    const std::pair<std::string, std::string> paper_wc{cell[0], column_of(cell[3])};
    const double paper_render = reasons.paper_render_at_100.contains(paper_wc)
                                    ? reasons.paper_render_at_100[paper_wc]
                                    : NAN;
    const std::tuple<std::string, int, std::string> a1{cell[0], 0, cell[1] + "/" + cell[3]};
    const double share = reasons.composite_share.contains(a1) ? reasons.composite_share[a1] : NAN;
    std::string reason = fmt::format("our render speed-up here is {} (paper's Figure 4: {})",
                                     num(our_render), num(paper_render));
    reason += fmt::format("; A1 spends {} of its render time compositing", num(share));
    reason += ro[i] > rp[i] ? "; we rank it higher" : "; we rank it lower";
    t.rows.push_back({cell[0], cell[1], cell[2], cell[3], num(ranked.ours[i]), num(ranked.paper[i]),
                      num(ro[i], "{:.1f}"), num(rp[i], "{:.1f}"), reason});
  }
  return t;
}

}  // namespace

StudyTables study_tables(const std::vector<StudyRow>& rows, const StudyConfig& config) {
  StudyTables out;
  if (config.phases.empty()) return out;
  const FirstPhase phase1 = first_phase(rows, config);
  RankedCells ranked;
  CellReasons reasons;
  out.tables.push_back(figure1(phase1));
  out.tables.push_back(figure2(phase1, ranked));
  out.tables.push_back(figure4(phase1, reasons));
  out.tables.push_back(table1(phase1, reasons));
  // Table 2 is of the last phase, if it varies the ranks.
  if (config.phases.size() > 1 && config.phases.back().ranks.size() > 1) {
    out.tables.push_back(table2(rows, config.phases.back().name));
  }
  out.tables.push_back(workloads_table(rows));
  out.spearman_cells = int(ranked.ours.size());
  out.spearman = spearman_rho(ranked.ours, ranked.paper);
  out.most_different = most_different(ranked, reasons);
  return out;
}

std::string spearman_note(const StudyTables& tables) {
  return tables.spearman_cells >= 3
             ? fmt::format(
                   "Spearman rank correlation of our Figure 2 cells and the paper's: {:.2f} "
                   "over {} cells",
                   tables.spearman, tables.spearman_cells)
             : fmt::format(
                   "Spearman rank correlation: not enough Figure 2 cells with a paper value ({})",
                   tables.spearman_cells);
}

std::string study_summary(const StudyTables& tables) {
  std::string all;
  for (const StudyTable& t : tables.tables) all += t.markdown() + "\n";
  all += spearman_note(tables) + "\n\n";
  if (!tables.most_different.rows.empty()) all += tables.most_different.markdown() + "\n";
  return all;
}

std::string write_study_tables(const std::filesystem::path& out, const StudyTables& tables) {
  std::filesystem::create_directories(out / "tables");
  for (const StudyTable& t : tables.tables) {
    write_owned_file(out / "tables" / (t.name + ".csv"), t.csv());
    write_owned_file(out / "tables" / (t.name + ".md"), t.markdown());
  }
  if (!tables.most_different.rows.empty()) {
    write_owned_file(out / "tables" / "figure2_differences.csv", tables.most_different.csv());
  }
  const std::string summary = study_summary(tables);
  write_owned_file(out / "tables" / "summary.md", summary);
  return summary;
}

}  // namespace cinesched
