cinesched_library(render
  SOURCES decomposition.cpp workload.cpp camera.cpp renderer.cpp field.cpp ply_check.cpp
          isosurface.cpp mesh_file.cpp colour_map.cpp recolour.cpp
  PUBLIC_HEADERS camera.hpp colour_map.hpp decomposition.hpp geometry.hpp image.hpp
                 isosurface.hpp normal_encoding.hpp
  DEPS embree TBB::tbb assimp::assimp)
# Let `#pragma omp simd` vectorise the pixel loops: GCC otherwise keeps a
# scalar sqrt call for errno and will not if-convert a select over an
# operation that could trap. Nothing in render/ reads errno or traps on FP
# exceptions; both flags leave IEEE results unchanged.
target_compile_options(cinesched_render PRIVATE -fno-math-errno -fno-trapping-math)
