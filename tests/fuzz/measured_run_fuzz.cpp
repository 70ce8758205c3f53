// Fuzz target: the reader of run.json, `--costs` and synth-trace files (and of
// traces, which replay_fuzz follows further): parse_measured_run
// (tasks/measured_run.hpp). Bad input must end in MeasuredRunError; a run
// that is accepted must hold what replay and the adaptive policy index.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "tasks/measured_run.hpp"
#include "tests/fuzz/fuzz_check.hpp"
#include "tests/fuzz/measured_run_checks.hpp"

namespace cinesched {
namespace {

std::optional<MeasuredRun> parse(const std::string& text, std::optional<int> ranks) {
  try {
    MeasuredRun run = parse_measured_run(text, "fuzz.json", ranks);
    check_measured_run(run);
    FUZZ_CHECK(!ranks || run.ranks == *ranks, "the rank count asked for");
    return run;
  } catch (const MeasuredRunError&) {
    return std::nullopt;
  }
}

// The rank counts a synth-trace file names (as `replay --ranks` would ask),
// a few at most.
std::vector<int> named_rank_counts(const std::string& text) {
  std::vector<int> out;
  const auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("rank_counts") || !j["rank_counts"].is_array()) return out;
  for (const auto& c : j["rank_counts"]) {
    if (out.size() == 4) break;
    if (c.is_object() && c.contains("ranks") && c["ranks"].is_number_integer()) {
      const auto r = c["ranks"].get<std::int64_t>();
      if (r >= -1 && r <= (1 << 21)) out.push_back(int(r));
    }
  }
  return out;
}

}  // namespace
}  // namespace cinesched

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cinesched;
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (const auto run = parse(text, std::nullopt)) {
    // The recorded rank count asked for again reads the same; another is refused
    // unless the file holds costs for it.
    const auto again = parse(text, run->ranks);
    FUZZ_CHECK(again && again->render == run->render, "the same file read twice");
    parse(text, run->ranks + 1);
  }
  for (int r : named_rank_counts(text)) parse(text, r);
  return 0;
}
