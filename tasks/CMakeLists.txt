cinesched_library(tasks
  SOURCES job.cpp plan_builder.cpp image_files.cpp cinema_database.cpp image_tasks.cpp
          run_job.cpp database_directory.cpp measured_run.cpp image_cost_model.cpp
          estimated_run.cpp cinema_sink.cpp callback_sink.cpp session.cpp
          workload_step.cpp time_budget.cpp subimage_dump.cpp
  DEPS cinesched::runtime cinesched::render cinesched::composite OpenImageIO::OpenImageIO
       nlohmann_json::nlohmann_json)
