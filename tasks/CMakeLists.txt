# The Cinema viewer's page and script, as data the library writes
# (tasks/cinema_viewer.hpp): kept as plain files under viewer/, embedded here.
file(READ viewer/index.html CINESCHED_VIEWER_INDEX_HTML)
file(READ viewer/cinema_viewer.js CINESCHED_VIEWER_JS)
configure_file(viewer/viewer_files.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/cinema_viewer_files.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS viewer/index.html
             viewer/cinema_viewer.js)
cinesched_library(tasks
  SOURCES job.cpp plan_builder.cpp image_files.cpp cinema_database.cpp image_tasks.cpp
          database_directory.cpp input_file.cpp measured_run.cpp image_cost_model.cpp
          estimated_run.cpp cinema_sink.cpp callback_sink.cpp
          workload_step.cpp time_budget.cpp subimage_dump.cpp image_codecs.cpp image_pool.cpp
          resume.cpp cinema_viewer.cpp recolour_database.cpp time_step_database.cpp
          output_paths.cpp
          shared_directory.cpp png_encoder.cpp ${CMAKE_CURRENT_BINARY_DIR}/cinema_viewer_files.cpp
  PUBLIC_HEADERS cinema_sink.hpp image_sink.hpp policy.hpp step_input.hpp
  DEPS cinesched::runtime cinesched::render cinesched::composite nlohmann_json::nlohmann_json
       PkgConfig::libdeflate ${CMAKE_DL_LIBS})

# OpenImageIO only in a module loaded on a rank's first OpenEXR file or image
# read (image_codecs.hpp): ranks that write none, or only PNG (png_encoder.cpp,
# in the library above), never map it. It sits beside the
# shared library in lib/, in the build tree as in an installed prefix, which
# is where the loader looks (image_codecs.cpp).
add_library(cinesched_codecs MODULE image_codecs_module.cpp exr_encoder.cpp)
target_include_directories(cinesched_codecs PRIVATE ${PROJECT_SOURCE_DIR} ${CINESCHED_PUBLIC_INCLUDE_DIR})
target_link_libraries(cinesched_codecs PRIVATE OpenImageIO::OpenImageIO)
set_target_properties(cinesched_codecs PROPERTIES OUTPUT_NAME cinesched_codecs PREFIX lib
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
add_dependencies(cinesched_tasks cinesched_codecs)
install(TARGETS cinesched_codecs LIBRARY DESTINATION lib)
