#pragma once
// The host's own composite/compositor.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's composite/compositor.hpp"
#endif
namespace host {
inline const char* composite_compositor_hpp() { return "host composite/compositor.hpp"; }
}  // namespace host
