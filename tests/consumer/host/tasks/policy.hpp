#pragma once
// The host's own tasks/policy.hpp: the name of a cinesched header, other content.
// consumer.cpp defines CONSUMER_IN_CINESCHED while it includes cinesched:
// a cinesched header that reached this file instead of its own stops the build.
#ifdef CONSUMER_IN_CINESCHED
#error "a cinesched header included the host's tasks/policy.hpp"
#endif
namespace host {
inline const char* tasks_policy_hpp() { return "host tasks/policy.hpp"; }
}  // namespace host
