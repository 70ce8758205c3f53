#pragma once
/// @brief Logger: the spdlog logger a host hands the library; null is silent.
///
/// spdlog's logger is only named here, not defined, so that a host that logs
/// nothing compiles without spdlog; one that logs includes spdlog itself and
/// passes a `std::make_shared<spdlog::logger>(...)`.
#include <memory>

namespace spdlog {
class logger;
}  // namespace spdlog

namespace cinesched {

using Logger = std::shared_ptr<spdlog::logger>;

}  // namespace cinesched
