#pragma once
/// @brief The paper's figures and tables from a study's rows, each beside the paper's value.
///
/// Which rows: Figures 1, 2 and 4 and Table 1 are of the config's first
/// phase (the paper's phase 1), Table 2 of its last phase if that varies the
/// rank count (phase 2). The paper's values are docs/paper/*.csv (see its
/// README: the figures of "Optimizing Multi-Image Sort-Last Parallel
/// Rendering"), built into the program (study/paper_reference.hpp).
#include <filesystem>
#include <string>
#include <vector>

#include "study/study.hpp"

namespace cinesched {

/// One table: CSV (header line first) and the same as markdown.
struct StudyTable {
  std::string name;   // file stem: figure1, figure2, figure4, table1, table2
  std::string title;  // one line
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;

  std::string csv() const;
  std::string markdown() const;
};

struct StudyTables {
  std::vector<StudyTable> tables;
  /// Spearman's rank correlation of our Figure 2 cells and the paper's, and
  /// how many cells both have (rho is NaN below 3).
  double spearman = 0;
  int spearman_cells = 0;
  /// The cells whose ranks differ most, with a reason drawn from the rows.
  StudyTable most_different;
};

StudyTables study_tables(const std::vector<StudyRow>& rows, const StudyConfig& config);

/// The line that says Spearman's rho of our Figure 2 cells and the paper's.
std::string spearman_note(const StudyTables& tables);

/// Every table as markdown, then Spearman's rho and the most different cells:
/// what `cinesched study` prints and tables/summary.md holds.
std::string study_summary(const StudyTables& tables);

/// Writes DIR/tables/: NAME.csv and NAME.md per table, figure2_differences.csv
/// and summary.md (each as this program's file, tasks/database_directory.hpp);
/// returns the summary. Throws what writing throws.
std::string write_study_tables(const std::filesystem::path& out, const StudyTables& tables);

/// Spearman's rho of two equally long series (ties get their mean rank).
double spearman_rho(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace cinesched
