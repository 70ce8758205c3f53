cinesched_library(policies
  SOURCES batching.cpp registry.cpp traditional.cpp render_then_composite.cpp
          multi_composite.cpp no_gather.cpp pipelined.cpp
          adaptive.cpp
  DEPS cinesched::tasks cinesched::runtime)
