find_package(GTest REQUIRED)
include(GoogleTest)

# Each area of the tree has its own test folder; folders appear as the
# corresponding code lands.
foreach(dir core task sim ground dds e2e rig cli security fuzz bench install)
  if(dir STREQUAL "bench" AND NOT CALIB_BUILD_BENCHMARKS)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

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
