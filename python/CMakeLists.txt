# The `cinesched` Python module: the Session for workflow engines, with an
# mpi4py communicator, numpy arrays in and images out as numpy arrays. The
# target is not named `cinesched` (that is the CLI); the file is. In the
# build tree it sits alone in this directory, so PYTHONPATH=<build>/python
# imports it.
# Defined, pybind11 adds no -flto of its own: the hot code is in the static
# libraries, built without LTO, and GCC's serial LTO link warned and cost time.
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
pybind11_add_module(cinesched_python MODULE module.cpp numpy_io.cpp study_module.cpp)
set_target_properties(cinesched_python PROPERTIES OUTPUT_NAME cinesched
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# A host like any other: the shared library (study/ included) and its public
# headers; study_module.cpp also reads the study's own headers in the tree.
target_link_libraries(cinesched_python PRIVATE cinesched::cinesched spdlog::spdlog
                                               nlohmann_json::nlohmann_json)
set_source_files_properties(study_module.cpp PROPERTIES INCLUDE_DIRECTORIES
                            "${PROJECT_SOURCE_DIR};${PROJECT_BINARY_DIR}/study")
# SYSTEM: mpi4py's header is Cython-generated and not -Wextra clean.
target_include_directories(cinesched_python SYSTEM PRIVATE ${CINESCHED_MPI4PY_INCLUDE})

# Installed where Debian's python3 looks for packages of the prefix
# (/usr/local/lib/python3.11/dist-packages for the default prefix).
set(CINESCHED_PYTHON_INSTALL_DIR
    lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "Where cmake --install puts the Python module, relative to the prefix")
# libcinesched.so is in the prefix's lib/, wherever the prefix has moved.
set(_to_lib lib)
cmake_path(RELATIVE_PATH _to_lib BASE_DIRECTORY ${CINESCHED_PYTHON_INSTALL_DIR})
set_target_properties(cinesched_python PROPERTIES INSTALL_RPATH "$ORIGIN/${_to_lib}")
install(TARGETS cinesched_python LIBRARY DESTINATION ${CINESCHED_PYTHON_INSTALL_DIR})
