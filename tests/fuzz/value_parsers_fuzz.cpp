// Fuzz target: the CLI's value parsers. The first byte names the parser, the
// rest is the value as typed (a corpus file "r512x512" is --resolution 512x512):
//   b parse_bytes (--budget)            w parse_workload (--workload)
//   c parse_camera_set (--camera)       k parse_compositor (--compositor)
//   n parse_rank_counts (--ranks)       r parse_resolution (--resolution)
//   p find_policy (--policy)            N network_preset (--network NAME)
//   j network_from_json (--network FILE, the file's text)
//   A the Job flags as `render` parses them (CLI11 validators, then to_job),
//     one argument per line; --costs left out (it names a file to read)
// Bad input must end in std::invalid_argument (a CLI::ParseError for A),
// which the CLI turns into exit 2; what is accepted must round-trip.
#include <nlohmann/json.hpp>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "composite/composite_cost.hpp"
#include "policies/policy.hpp"
#include "tests/fuzz/fuzz_check.hpp"
#include "tools/job_options.hpp"
#include "study/rank_counts.hpp"

namespace cinesched {
namespace {

void bytes(const std::string& v) {
  const std::uint64_t b = parse_bytes(v);
  // A plain count of up to 15 digits is that many bytes, exactly.
  if (!v.empty() && v.size() <= 15 &&
      std::all_of(v.begin(), v.end(), [](unsigned char c) { return std::isdigit(c); })) {
    FUZZ_CHECK(b == std::stoull(v), "a plain byte count");
  }
}

void workload(const std::string& v) {
  const WorkloadSpec w = parse_workload(v);
  FUZZ_CHECK(to_string(w) == v, "a workload's name round-trips");
}

void camera(const std::string& v) {
  FUZZ_CHECK(to_string(parse_camera_set(v)) == v, "a camera set's name round-trips");
}

void compositor(const std::string& v) {
  FUZZ_CHECK(to_string(parse_compositor(v)) == v, "a compositor's name round-trips");
}

void rank_counts(const std::string& v) {
  std::vector<int> counts = parse_rank_counts(v);
  FUZZ_CHECK(!counts.empty(), "no rank count");
  for (int c : counts) FUZZ_CHECK(c >= 1 && c <= kMaxRankCount, "a rank count out of range");
  std::sort(counts.begin(), counts.end());
  FUZZ_CHECK(std::adjacent_find(counts.begin(), counts.end()) == counts.end(), "a count twice");
}

void resolution(const std::string& v) {
  int w = 0, h = 0;
  if (!parse_resolution(v, w, h)) return;
  FUZZ_CHECK(w >= 1 && h >= 1 && w <= kMaxImageSide && h <= kMaxImageSide, "a side");
  // Digits, one x, digits (leading zeros allowed): nothing else is a size.
  const std::size_t x = v.find('x');
  auto digits = [](std::string_view d) {
    return !d.empty() &&
           std::all_of(d.begin(), d.end(), [](unsigned char c) { return std::isdigit(c); });
  };
  FUZZ_CHECK(digits(std::string_view(v).substr(0, x)) && digits(std::string_view(v).substr(x + 1)),
             "a resolution of digits x digits");
  FUZZ_CHECK(std::stoi(v.substr(0, x)) == w && std::stoi(v.substr(x + 1)) == h, "its sides");
}

void policy(const std::string& v) { FUZZ_CHECK(find_policy(v).name == v, "a policy's name"); }

void network_name(const std::string& v) {
  FUZZ_CHECK(network_preset(v).name == v, "a network's name");
}

void network_file(const std::string& v) {
  // replay reads the file with nlohmann::json::parse and reports its
  // exceptions as bad input; what network_from_json gets is well-formed.
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(v);
  } catch (const nlohmann::json::exception&) {
    return;
  }
  const NetworkModel n = network_from_json(j);
  for (double x : {n.latency_seconds, n.message_seconds, n.bandwidth_bytes_per_second,
                   n.composite_bytes_per_second, n.scan_pixels_per_second}) {
    FUZZ_CHECK(std::isfinite(x) && x > 0, "a network figure");
  }
}

void job_flags(const std::string& v) {
  std::vector<std::string> args;
  std::size_t start = 0;
  while (start <= v.size() && args.size() < 64) {
    const std::size_t end = std::min(v.find('\n', start), v.size());
    args.push_back(v.substr(start, end - start));
    start = end + 1;
  }
  std::reverse(args.begin(), args.end());  // CLI11 takes them last first
  CLI::App app;
  JobOptions options;
  add_job_options(app, options, /*allow_all=*/true);
  app.remove_option(app.get_option("--costs"));
  try {
    app.parse(args);
  } catch (const CLI::ParseError&) {
    return;
  }
  // Validated flags make a Job, or a refusal that names the flag.
  const Job job = to_job(options);
  FUZZ_CHECK(job.images >= 1 && job.images <= 100000, "--images");
  FUZZ_CHECK(job.width >= 1 && job.width <= kMaxImageSide, "--resolution");
  FUZZ_CHECK(job.height >= 1 && job.height <= kMaxImageSide, "--resolution");
  FUZZ_CHECK(job.cells >= 1 && job.cells <= kMaxCells, "--cells");
}

}  // namespace
}  // namespace cinesched

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cinesched;
  if (size == 0) return 0;
  const std::string value(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0]) {
      case 'b':
        bytes(value);
        break;
      case 'w':
        workload(value);
        break;
      case 'c':
        camera(value);
        break;
      case 'k':
        compositor(value);
        break;
      case 'n':
        rank_counts(value);
        break;
      case 'r':
        resolution(value);
        break;
      case 'p':
        policy(value);
        break;
      case 'N':
        network_name(value);
        break;
      case 'j':
        network_file(value);
        break;
      case 'A':
        job_flags(value);
        break;
      default:
        break;
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
