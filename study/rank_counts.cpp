#include "study/rank_counts.hpp"

#include <algorithm>
#include <charconv>
#include <stdexcept>

namespace cinesched {
namespace {

// A whole decimal integer in 1..kMaxRankCount, or throws.
int parse_count(std::string_view item, std::string_view whole) {
  int value = 0;
  const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), value);
  if (item.empty() || ec != std::errc() || end != item.data() + item.size() || value < 1 ||
      value > kMaxRankCount) {
    throw std::invalid_argument("'" + std::string(item) + "' in '" + std::string(whole) +
                                "' is not a rank count in 1.." + std::to_string(kMaxRankCount) +
                                "; expected " + rank_counts_forms());
  }
  return value;
}

}  // namespace

std::string rank_counts_forms() {
  return "N, a comma list N1,N2,... or A..B (every perfect cube k^3 in [A, B], e.g. 512..4096), "
         "each count in 1.." +
         std::to_string(kMaxRankCount);
}

std::vector<int> parse_rank_counts(std::string_view text) {
  std::vector<int> counts;
  auto add = [&](int p) {
    if (std::find(counts.begin(), counts.end(), p) != counts.end()) {
      throw std::invalid_argument("rank count " + std::to_string(p) + " is listed twice in '" +
                                  std::string(text) + "'");
    }
    counts.push_back(p);
  };
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string_view item = text.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (const std::size_t dots = item.find(".."); dots != std::string_view::npos) {
      const int a = parse_count(item.substr(0, dots), text);
      const int b = parse_count(item.substr(dots + 2), text);
      if (a > b) {
        throw std::invalid_argument("range '" + std::string(item) + "' has A > B; expected " +
                                    rank_counts_forms());
      }
      const std::size_t before = counts.size();
      for (int k = 1; k * k * k <= b; ++k) {
        if (k * k * k >= a) add(k * k * k);
      }
      if (counts.size() == before) {
        throw std::invalid_argument("range '" + std::string(item) +
                                    "' contains no perfect cube k^3; expected " +
                                    rank_counts_forms());
      }
    } else {
      add(parse_count(item, text));
    }
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return counts;
}

}  // namespace cinesched
