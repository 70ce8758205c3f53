#pragma once
// The host's own render/image.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's render/image.hpp"
#endif
namespace host {
inline const char* render_image_hpp() { return "host render/image.hpp"; }
}  // namespace host
