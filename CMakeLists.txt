cmake_minimum_required(VERSION 3.25)
project(tracker_camera_calibration VERSION 0.1.0 LANGUAGES C CXX)
# C is enabled because idlc_generate compiles its generated .c files inside the
# targets that link the topic library (see ../shared/spec/dds-notes.md).

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CALIB_BUILD_TESTS "Build unit, end-to-end tests and benchmarks" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ERFA REQUIRED IMPORTED_TARGET erfa)

# Flight-code rules (../shared/spec/design.md): no exceptions, no RTTI.
set(CALIB_FSW_FLAGS -fno-exceptions -fno-rtti)
set(CALIB_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

add_subdirectory(fsw)
# sim/dds holds the calib-sim DDS process (it needs idl/ and sim/).
foreach(dir idl sim sim/dds ground)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(CALIB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
