#include "runtime/memory_budget.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cctype>
#include <cmath>

namespace cinesched {

bool MemoryBudget::try_reserve(std::uint64_t bytes) {
  if (!fits(bytes)) return false;
  reserved_ += bytes;
  peak_ = std::max(peak_, reserved_);
  return true;
}

void MemoryBudget::release(std::uint64_t bytes) {
  if (bytes > reserved_) {
    throw std::logic_error(
        fmt::format("released {} bytes but only {} are reserved", bytes, reserved_));
  }
  reserved_ -= bytes;
}

std::uint64_t parse_bytes(const std::string& text) {
  const std::string accepted =
      "a byte count such as 1048576, 256MiB, 1.5GiB, 64MB, 512KiB, or 'unlimited'";
  std::string lower;
  for (char c : text) lower += char(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "unlimited") return kUnlimitedBytes;
  std::size_t pos = 0;
  double value = 0;
  try {
    value = std::stod(lower, &pos);
  } catch (const std::exception&) {
    throw std::invalid_argument("'" + text + "' is not " + accepted);
  }
  std::string unit = lower.substr(pos);
  unit.erase(std::remove(unit.begin(), unit.end(), ' '), unit.end());
  struct Unit {
    const char* name;
    double scale;
  };
  static constexpr Unit units[] = {{"", 1},
                                   {"b", 1},
                                   {"k", 1024},
                                   {"kib", 1024},
                                   {"kb", 1e3},
                                   {"m", 1 << 20},
                                   {"mib", 1 << 20},
                                   {"mb", 1e6},
                                   {"g", 1 << 30},
                                   {"gib", 1 << 30},
                                   {"gb", 1e9},
                                   {"t", 1099511627776.0},
                                   {"tib", 1099511627776.0},
                                   {"tb", 1e12}};
  for (const Unit& u : units) {
    if (unit == u.name) {
      double bytes = value * u.scale;
      if (std::isnan(bytes)) throw std::invalid_argument("'" + text + "' is not " + accepted);
      if (bytes < 0) {
        throw std::invalid_argument("'" + text + "' is negative; expected " + accepted);
      }
      // 2^64 is the first value a uint64 cannot hold.
      if (bytes >= 18446744073709551616.0) {
        throw std::invalid_argument("'" + text + "' is out of range: at most 16 EiB");
      }
      return std::uint64_t(std::nearbyint(bytes));
    }
  }
  throw std::invalid_argument("'" + text + "' has an unknown unit; expected " + accepted);
}

std::string format_bytes(std::uint64_t bytes) {
  if (bytes == kUnlimitedBytes) return "unlimited";
  const char* names[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = double(bytes);
  int k = 0;
  while (v >= 1024 && k < 4) {
    v /= 1024;
    ++k;
  }
  return k == 0 ? fmt::format("{} B", bytes)
                : fmt::format("{:.1f} {} ({} bytes)", v, names[k], bytes);
}

}  // namespace cinesched
