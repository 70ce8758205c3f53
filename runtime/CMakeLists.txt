cinesched_library(runtime
  SOURCES comm.cpp plan.cpp memory_budget.cpp scheduler.cpp task_context.cpp executor.cpp
          simulator.cpp trace.cpp progress.cpp error.cpp log.cpp kind_times.cpp
          node_memory.cpp atomic_file.cpp
  PUBLIC_HEADERS comm.hpp error.hpp logger.hpp memory_budget.hpp observer.hpp plan.hpp
                 progress.hpp trace.hpp
  DEPS MPI::MPI_CXX TBB::tbb spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)
