#pragma once
// The host's own runtime/log.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's runtime/log.hpp"
#endif
namespace host {
inline const char* runtime_log_hpp() { return "host runtime/log.hpp"; }
}  // namespace host
