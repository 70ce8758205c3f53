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

if(CINESCHED_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(CINESCHED_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
