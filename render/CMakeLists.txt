cinesched_library(render
  SOURCES image.cpp decomposition.cpp workload.cpp camera.cpp renderer.cpp
  DEPS embree TBB::tbb assimp::assimp)
