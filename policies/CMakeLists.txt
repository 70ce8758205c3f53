cinesched_library(policies
  SOURCES batching.cpp registry.cpp traditional.cpp render_then_composite.cpp
          multi_composite.cpp no_gather.cpp render_composite_overlap.cpp pipelined.cpp
          adaptive.cpp prediction.cpp plan_size.cpp
  PUBLIC_HEADERS policy.hpp
  DEPS cinesched::tasks cinesched::runtime)
