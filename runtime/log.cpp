#include "runtime/log.hpp"

namespace cinesched {

Logger or_silent(Logger log) {
  if (log) return log;
  // Constructed directly, not through spdlog's factories, so that it never
  // enters spdlog's registry: nothing of the host's process state changes.
  static const Logger silent = std::make_shared<spdlog::logger>("cinesched-silent");
  return silent;
}

}  // namespace cinesched
