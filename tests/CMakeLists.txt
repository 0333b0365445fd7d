find_package(GTest REQUIRED)
include(GoogleTest)

# The sanitizer build compiles the tests' own code at -O0 (the libraries under
# test keep -O1): there a test file's Eigen templates and gtest macros cost
# about twice as much at -O1 (docs/testing.md "CI"). A test binary whose own
# code does heavy arithmetic keeps -O1: calib_test_optimised(TARGET). It must
# be the whole binary: the linker keeps one copy of each inline template
# (Eigen's solvers), possibly a -O0 one, for the library code as well.
if(CALIB_SANITIZE AND NOT CALIB_FUZZ)
  add_compile_options(-O0)
endif()
function(calib_test_optimised target)
  if(CALIB_SANITIZE AND NOT CALIB_FUZZ)
    target_compile_options(${target} PRIVATE -O1)
  endif()
endfunction()

# A no-heap test of a folder (core, task): tests/common/allocation_counter.cpp
# replaces the global allocation functions for the whole binary, so each is
# an executable of its own; not in a sanitizer build, whose runtime owns them
# (the normal build runs them). calib_no_heap_test(TARGET SOURCE TEST TIMEOUT LABEL LIB...)
function(calib_no_heap_test target source test timeout label)
  if(CALIB_SANITIZE OR CALIB_FUZZ)
    return()
  endif()
  add_executable(${target} ${CMAKE_SOURCE_DIR}/tests/common/allocation_counter.cpp ${source})
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/tests/common ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest)
  target_compile_options(${target} PRIVATE ${CALIB_WARNINGS})
  add_test(NAME ${test} COMMAND ${target})
  set_tests_properties(${test} PROPERTIES TIMEOUT ${timeout} LABELS ${label})
endfunction()

# Each area of the tree has its own test folder; folders appear as the
# corresponding code lands. CALIB_TEST_SET product (the first pass of
# .ci/test, docs/testing.md "CI"): only what a sanitizer build cannot run or
# must not time - the no-heap tests (core, task, dds: each folder's
# CMakeLists declares them first and returns) and the heap reservation's (dds), the benchmarks, the install
# tree - and the SIL demo on the product's binaries; the sanitizer pass runs
# every other test.
if(CALIB_TEST_SET STREQUAL "product")
  set(CALIB_TEST_DIRS core task dds bench install)
else()
  set(CALIB_TEST_DIRS core task sim ground dds e2e rig cli security fuzz bench install)
endif()
foreach(dir IN LISTS CALIB_TEST_DIRS)
  if(dir STREQUAL "bench" AND NOT CALIB_BUILD_BENCHMARKS)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
    list(APPEND calib_test_dirs_added ${dir})
  endif()
endforeach()

# In the sanitizer build every test executable parses gtest and Eigen once,
# from a precompiled header, instead of once per source file (at -O0 under
# ASan the two headers are ~2.5 s of each test file's compile; docs/testing.md
# "CI"). Only there: the normal build keeps compiling each file on its own
# includes, so a missing include still fails it.
if(CALIB_SANITIZE AND NOT CALIB_FUZZ)
  foreach(dir IN LISTS calib_test_dirs_added)
    get_property(targets DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir} PROPERTY BUILDSYSTEM_TARGETS)
    foreach(t IN LISTS targets)
      get_target_property(type ${t} TYPE)
      if(type STREQUAL "EXECUTABLE" AND t MATCHES "^test_")
        target_precompile_headers(${t} PRIVATE <gtest/gtest.h> <Eigen/Dense>)
      endif()
    endforeach()
  endforeach()
endif()

# The README's first command, the SIL demo (tools/sil_demo.sh: three processes
# over loopback DDS), on this tree's binaries; domain 227.
add_test(NAME tools.sil_demo COMMAND bash ${CMAKE_SOURCE_DIR}/tools/sil_demo.sh ${CMAKE_BINARY_DIR})
set_tests_properties(tools.sil_demo PROPERTIES LABELS tools TIMEOUT 150 ENVIRONMENT
  "CALIB_DDS_DOMAIN=227;SIL_OUT=${CMAKE_CURRENT_BINARY_DIR}/sil_demo;SIL_TIMEOUT_S=120")

# Three days of sim time in one run through the three processes (tools/soak.sh,
# sim/scenarios/soak_3days.toml, domain 44; 37,891 ticks, a few seconds):
# every tick acknowledged, every estimate accounted for, and calib-task's
# resident memory flat and no page faulted in after the warm-up (its reserved
# heap, docs/reliability.md "Soak"). Not in a sanitizer build: its malloc is
# not glibc's, so the task reserves nothing there.
if(NOT CALIB_SANITIZE AND NOT CALIB_FUZZ)
  add_test(NAME tools.soak_3days COMMAND bash ${CMAKE_SOURCE_DIR}/tools/soak.sh ${CMAKE_BINARY_DIR}
    ${CMAKE_CURRENT_BINARY_DIR}/soak 1)
  set_tests_properties(tools.soak_3days PROPERTIES LABELS tools TIMEOUT 180 ENVIRONMENT
    "SOAK_SCENARIO=${CMAKE_SOURCE_DIR}/sim/scenarios/soak_3days.toml")
endif()
if(CALIB_TEST_SET STREQUAL "product")
  return()
endif()

# The layer check (tools/check_layers.py) proves it catches a bad edge.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME tools.check_layers_self_test COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/check_layers.py --self-test)
  add_test(NAME tools.check_layers COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/check_layers.py ${CMAKE_SOURCE_DIR})
  # Every mutant of tools/mutants.toml still applies (its text is in the tree
  # exactly once): code that moves takes its mutants along (docs/testing.md).
  add_test(NAME tools.mutants_apply COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/mutate.py --check)
  set_tests_properties(tools.check_layers_self_test tools.check_layers tools.mutants_apply PROPERTIES LABELS tools TIMEOUT 60)
endif()
