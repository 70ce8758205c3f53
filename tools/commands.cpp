#include "tools/commands.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "runtime/error.hpp"

namespace cinesched {

std::string agreed_problem(const Comm& comm, const std::string& problem) {
  try {
    all_or_none(comm, "checking the input", [&] {
      if (!problem.empty()) throw std::invalid_argument(problem);
    });
  } catch (const Error& e) {
    return e.rank() == 0 ? e.message() : fmt::format("rank {}: {}", e.rank(), e.message());
  }
  return {};
}

}  // namespace cinesched
