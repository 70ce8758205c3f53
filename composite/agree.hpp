#pragma once
/// @brief Collective argument check: all ranks throw together or none does.
#include <cstdint>
#include <string>
#include <string_view>

#include "runtime/comm.hpp"

namespace cinesched {

/// FNV-1a hash of the arguments that must be equal on every rank.
class Signature {
 public:
  template <class T>
  void add(T value) {
    const auto v = static_cast<std::uint64_t>(value);
    for (int byte = 0; byte < 8; ++byte) {
      hash_ = (hash_ ^ ((v >> (8 * byte)) & 0xFFu)) * 0x100000001B3ull;
    }
  }
  std::uint64_t value() const { return hash_; }

 private:
  std::uint64_t hash_ = 0xCBF29CE484222325ull;
};

/// Throws CollectiveError (a std::invalid_argument, runtime/error.hpp) on
/// every rank if `error` is set on any rank or the signatures differ; `what`
/// names the operation.
void agree(const Comm& comm, const std::string& error, const Signature& signature,
           std::string_view what);

}  // namespace cinesched
