#pragma once
/// @brief The rank counts a `synth-trace` measures: `--ranks N`, `N1,N2,...` or `A..B`.
///
/// `A..B` stands for every perfect cube k^3 in [A, B]: the paper ran only cube
/// counts (Lulesh needs them), so `--ranks 512..4096` is its phase 2
/// (512, 729, 1000, ..., 4096 = 8^3 .. 16^3).
#include <string>
#include <string_view>
#include <vector>

namespace cinesched {

/// Largest rank count accepted, as for `plan --ranks`.
inline constexpr int kMaxRankCount = 65536;

/// The allowed forms, for help texts and error messages.
std::string rank_counts_forms();

/// Parses a comma list whose items are counts `N` or ranges `A..B`, each
/// count in 1..kMaxRankCount and none twice, in the order given. Throws
/// std::invalid_argument naming the offending item and the allowed forms.
std::vector<int> parse_rank_counts(std::string_view text);

}  // namespace cinesched
