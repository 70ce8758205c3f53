cinesched_library(tasks
  SOURCES job.cpp plan_builder.cpp image_files.cpp cinema_database.cpp image_tasks.cpp
          run_job.cpp database_directory.cpp measured_run.cpp image_cost_model.cpp
          estimated_run.cpp cinema_sink.cpp callback_sink.cpp session.cpp
          workload_step.cpp time_budget.cpp subimage_dump.cpp image_codecs.cpp image_pool.cpp
          resume.cpp
  DEPS cinesched::runtime cinesched::render cinesched::composite nlohmann_json::nlohmann_json
       ${CMAKE_DL_LIBS})

# OpenImageIO only in a module loaded on a rank's first image file
# (image_codecs.hpp): ranks that write none never map it.
add_library(cinesched_codecs MODULE image_codecs_module.cpp png_encoder.cpp exr_encoder.cpp)
target_include_directories(cinesched_codecs PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(cinesched_codecs PRIVATE OpenImageIO::OpenImageIO PkgConfig::libdeflate)
set_target_properties(cinesched_codecs PROPERTIES OUTPUT_NAME cinesched_codecs PREFIX lib)
add_dependencies(cinesched_tasks cinesched_codecs)
target_compile_definitions(cinesched_tasks PRIVATE
  CINESCHED_CODECS_BUILD_PATH="$<TARGET_FILE:cinesched_codecs>")
# Hosts find the installed module through their RUNPATH.
target_link_options(cinesched_tasks INTERFACE
  "$<INSTALL_INTERFACE:LINKER:-rpath,$<INSTALL_PREFIX>/lib>")
install(TARGETS cinesched_codecs LIBRARY DESTINATION lib)
