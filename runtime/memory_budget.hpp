#pragma once
/// @brief MemoryBudget: exact byte accounting for one rank.
///
/// Reservations are refused, never overdrawn: `try_reserve` either takes the
/// bytes and keeps `reserved() <= limit()`, or takes nothing. The peak is the
/// highest `reserved()` ever seen, which run.json reports.
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include <cinesched/runtime/error.hpp>

namespace cinesched {

inline constexpr std::uint64_t kUnlimitedBytes = std::numeric_limits<std::uint64_t>::max();

/// Thrown when a plan can never run within the budget; says both numbers.
/// Local (runtime/error.hpp): the caller's input once agreed.
class BudgetError : public std::runtime_error, public BadInput {
 public:
  using std::runtime_error::runtime_error;
};

class MemoryBudget {
 public:
  explicit MemoryBudget(std::uint64_t limit = kUnlimitedBytes) : limit_(limit) {}

  std::uint64_t limit() const { return limit_; }
  std::uint64_t reserved() const { return reserved_; }
  std::uint64_t peak() const { return peak_; }
  bool fits(std::uint64_t bytes) const { return bytes <= limit_ - reserved_; }

  bool try_reserve(std::uint64_t bytes);
  /// Returns bytes reserved earlier; releasing more than is held is a bug.
  void release(std::uint64_t bytes);

 private:
  std::uint64_t limit_;
  std::uint64_t reserved_ = 0;
  std::uint64_t peak_ = 0;
};

/// Parses "1048576", "256MiB", "1.5GiB", "64MB", "512KiB" (binary and
/// decimal units, case-insensitive B suffix optional) or "unlimited".
/// Throws std::invalid_argument naming the accepted forms.
std::uint64_t parse_bytes(const std::string& text);
/// "256.0 MiB" style, for messages.
std::string format_bytes(std::uint64_t bytes);

}  // namespace cinesched
