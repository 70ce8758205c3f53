# Every dependency is a Debian 12 package found through its CMake config or
# CMake's own Find module; nothing is vendored or downloaded.
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(Threads REQUIRED)
# libdeflate (the PNG encoder of the tasks library, tasks/png_encoder.hpp; the CRC-32 of a
# mesh file's resume key, tasks/resume.cpp)
# ships a pkg-config file in Debian 12 and no CMake config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(libdeflate REQUIRED IMPORTED_TARGET libdeflate)

# Debian's OpenImageIO config lists /usr/include/opencv4 among the include
# directories of its imported target although libopenimageio-dev does not
# depend on OpenCV; CMake then refuses to use the target. We use no OpenCV
# API, so strip the stale directory instead of installing OpenCV.
foreach(_oiio_target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  if(TARGET ${_oiio_target})
    foreach(_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
      get_target_property(_dirs ${_oiio_target} ${_prop})
      if(_dirs)
        list(FILTER _dirs EXCLUDE REGEX "opencv4")
        set_target_properties(${_oiio_target} PROPERTIES ${_prop} "${_dirs}")
      endif()
    endforeach()
  endif()
endforeach()

# The Python module is for the interpreter whose packages it uses: numpy,
# mpi4py and pybind11 are Debian's (tools/install_deps.sh), installed for
# /usr/bin/python3, while a pyenv or virtualenv python3 often comes first on
# PATH and has none of them. -DPython_EXECUTABLE=... chooses another one.
if(CINESCHED_BUILD_PYTHON)
  if(EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module is built for")
  endif()
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  # mpi4py's C API (PyMPIComm_Get) turns an mpi4py communicator into MPI_Comm.
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import mpi4py; print(mpi4py.get_include())"
                  RESULT_VARIABLE _mpi4py_rc OUTPUT_VARIABLE CINESCHED_MPI4PY_INCLUDE
                  ERROR_VARIABLE _mpi4py_err OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_mpi4py_rc OR NOT EXISTS "${CINESCHED_MPI4PY_INCLUDE}/mpi4py/mpi4py.h")
    message(FATAL_ERROR "${Python_EXECUTABLE} cannot import mpi4py (${_mpi4py_err}): install "
                        "python3-mpi4py (tools/install_deps.sh) or pass -DCINESCHED_BUILD_PYTHON=OFF")
  endif()
endif()

if(CINESCHED_BUILD_TESTS)
  find_package(GTest REQUIRED)
  # Every PNG the tests write is checked by Debian's pngcheck too.
  find_program(CINESCHED_PNGCHECK pngcheck REQUIRED)
endif()
if(CINESCHED_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
