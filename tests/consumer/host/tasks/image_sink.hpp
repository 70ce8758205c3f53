#pragma once
// The host's own tasks/image_sink.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's tasks/image_sink.hpp"
#endif
namespace host {
inline const char* tasks_image_sink_hpp() { return "host tasks/image_sink.hpp"; }
}  // namespace host
