cinesched_library(composite
  SOURCES compositor.cpp pixel_kernels.cpp active_pixels.cpp swap_schedule.cpp
          swap_composite.cpp direct_send.cpp binary_swap.cpp radix_k.cpp registry.cpp
          agree.cpp gather.cpp buffer_pool.cpp subimage_dump.cpp composite_cost.cpp
  DEPS cinesched::runtime cinesched::render OpenImageIO::OpenImageIO
       nlohmann_json::nlohmann_json)
