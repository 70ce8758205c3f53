#pragma once
/// @brief Where the library logs: a logger the host hands in, never spdlog's default.
///
/// Library code logs only through a `Logger` it was given. Without one it is
/// silent: the host's default logger, its pattern and its sinks are the host's.
#include <spdlog/logger.h>

#include "runtime/logger.hpp"

namespace cinesched {

/// `log`, or a logger without sinks (not registered with spdlog) when null.
Logger or_silent(Logger log);

}  // namespace cinesched
