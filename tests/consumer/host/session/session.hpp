#pragma once
// The host's own session/session.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's session/session.hpp"
#endif
namespace host {
inline const char* session_session_hpp() { return "host session/session.hpp"; }
}  // namespace host
