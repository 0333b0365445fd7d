cmake_minimum_required(VERSION 3.25)
project(tracker_camera_calibration VERSION 0.2.0 LANGUAGES C CXX)
# C is enabled because idlc_generate compiles its generated .c files inside the
# targets that link the topic library (docs/dds.md, "code generation").

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CALIB_BUILD_TESTS "Build unit, end-to-end tests and benchmarks" ON)
# The sanitizer pass of .ci/test leaves the benchmarks out: the normal build
# runs each once, and a timing under ASan measures the sanitizer.
option(CALIB_BUILD_BENCHMARKS "Build tests/bench (with CALIB_BUILD_TESTS)" ON)
# Which tests (with CALIB_BUILD_TESTS): all, or product - only those a
# sanitizer build cannot run (the no-heap tests, the benchmarks, the install
# tree) and the SIL demo. .ci/test builds the product with `product` and runs
# every other test in its sanitizer build, so each test runs once.
set(CALIB_TEST_SET "all" CACHE STRING "Tests to build: all | product (tests/CMakeLists.txt)")
set_property(CACHE CALIB_TEST_SET PROPERTY STRINGS all product)
if(NOT CALIB_TEST_SET MATCHES "^(all|product)$")
  message(FATAL_ERROR "CALIB_TEST_SET must be all or product, not '${CALIB_TEST_SET}'")
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ERFA REQUIRED IMPORTED_TARGET erfa)

# Flight-code rules (docs/architecture.md): no exceptions, no RTTI.
set(CALIB_FSW_FLAGS -fno-exceptions -fno-rtti)
# Warnings are errors for the project's own code. -Wsign-conversion stays off:
# Eigen's Index is signed and our counters are unsigned, and the casts it would
# demand at every container access hide more than they show.
option(CALIB_WERROR "Treat warnings in the project's own targets as errors" ON)
set(CALIB_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(CALIB_WERROR)
  list(APPEND CALIB_WARNINGS -Werror)
endif()

# Sanitizer builds (docs/testing.md): CALIB_SANITIZE compiles everything with
# AddressSanitizer and UndefinedBehaviorSanitizer (the CI runs the whole suite
# so); CALIB_FUZZ (clang) adds libFuzzer's coverage instrumentation and makes
# the tests/fuzz harnesses fuzzers.
option(CALIB_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(CALIB_FUZZ "Build tests/fuzz as libFuzzer fuzzers (clang; implies CALIB_SANITIZE)" OFF)
if(CALIB_SANITIZE OR CALIB_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 with ASan reports -Wmaybe-uninitialized inside libstdc++'s
    # std::function / <regex> (false positives, not in the normal build).
    list(APPEND CALIB_WARNINGS -Wno-maybe-uninitialized)
  endif()
endif()
if(CALIB_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Include roots with a project prefix, one per library: calib_public_headers(T P [DIR])
# links every header of DIR (default: the calling folder) into BUILD/include/T/calib/P/, and
# makes that T's only public include directory. A target therefore sees
# "calib/P/x.hpp" of exactly the libraries it links, and an include edge that
# goes up the layers fails to compile (tools/check_layers.py checks the same
# from the sources; docs/architecture.md shows the graph and how to add a
# header or a library).
function(calib_public_headers target prefix)
  set(root ${CMAKE_BINARY_DIR}/include/${target})
  file(REMOVE_RECURSE ${root})
  file(MAKE_DIRECTORY ${root}/calib/${prefix})
  set(dir ${CMAKE_CURRENT_SOURCE_DIR})
  if(ARGC GREATER 2)
    set(dir ${ARGV2})
  endif()
  file(GLOB headers CONFIGURE_DEPENDS ${dir}/*.hpp)
  foreach(h IN LISTS headers)
    get_filename_component(name ${h} NAME)
    file(CREATE_LINK ${h} ${root}/calib/${prefix}/${name} SYMBOLIC)
  endforeach()
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${root}>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # For cmake/install.cmake: installed libraries take their headers to include/calib/P/.
  set_target_properties(${target} PROPERTIES CALIB_HEADERS "${headers}" CALIB_HEADER_PREFIX "${prefix}")
endfunction()

add_subdirectory(fsw)
# sim/dds holds the calib-sim DDS process (it needs idl/ and sim/).
foreach(dir idl sim sim/dds ground)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

include(cmake/install.cmake)
include(cmake/man_pages.cmake)

if(CALIB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
