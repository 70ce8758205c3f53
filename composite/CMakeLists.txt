cinesched_library(composite
  SOURCES compositor.cpp
  DEPS cinesched::runtime cinesched::render)
