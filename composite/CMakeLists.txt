cinesched_library(composite
  SOURCES compositor.cpp pixel_kernels.cpp active_pixels.cpp swap_schedule.cpp
          swap_composite.cpp direct_send.cpp binary_swap.cpp radix_k.cpp registry.cpp
          agree.cpp gather.cpp buffer_pool.cpp composite_cost.cpp
          shared_arena.cpp shared_composite.cpp
  PUBLIC_HEADERS compositor.hpp
  # render/image.hpp is header-only: the compositor needs the image type,
  # not Embree or Assimp.
  DEPS cinesched::runtime)
