cinesched_library(runtime
  SOURCES comm.cpp
  DEPS MPI::MPI_CXX TBB::tbb spdlog::spdlog fmt::fmt)
