#pragma once
// The host's own render/colour_map.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's render/colour_map.hpp"
#endif
namespace host {
inline const char* render_colour_map_hpp() { return "host render/colour_map.hpp"; }
}  // namespace host
