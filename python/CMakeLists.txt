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
target_link_libraries(cinesched_python PRIVATE cinesched::cinesched cinesched::study)
# SYSTEM: mpi4py's header is Cython-generated and not -Wextra clean.
target_include_directories(cinesched_python SYSTEM PRIVATE ${CINESCHED_MPI4PY_INCLUDE})

# Installed where Debian's python3 looks for packages of the prefix
# (/usr/local/lib/python3.11/dist-packages for the default prefix).
set(CINESCHED_PYTHON_INSTALL_DIR
    lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
    CACHE STRING "Where cmake --install puts the Python module, relative to the prefix")
install(TARGETS cinesched_python LIBRARY DESTINATION ${CINESCHED_PYTHON_INSTALL_DIR})
