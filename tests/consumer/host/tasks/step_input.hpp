#pragma once
// The host's own tasks/step_input.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's tasks/step_input.hpp"
#endif
namespace host {
inline const char* tasks_step_input_hpp() { return "host tasks/step_input.hpp"; }
}  // namespace host
