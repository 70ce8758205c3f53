# The hosts of the engine: the Session (what an embedding application uses)
# and run_job (the CLI's batch run on a Session). Above policies/, so that
# the Session can default to a policy of the registry.
cinesched_library(session
  SOURCES session.cpp run_job.cpp view_figures.cpp
  PUBLIC_HEADERS session.hpp
  DEPS cinesched::policies cinesched::tasks cinesched::runtime)
