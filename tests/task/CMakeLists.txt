# Tests of the calibration task (fsw/task). Label: task.
# Allocation counting replaces the global allocation functions, which a
# sanitizer build's runtime owns: heap use is checked by the normal build.
if(NOT CALIB_SANITIZE AND NOT CALIB_FUZZ)
  # It replaces the global operator new/delete for the whole
  # binary, so it lives in its own executable.
  add_executable(test_task_no_heap ${CMAKE_SOURCE_DIR}/tests/common/allocation_counter.cpp test_task_no_heap.cpp)
  target_include_directories(test_task_no_heap PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)
  target_link_libraries(test_task_no_heap PRIVATE calib_task GTest::gtest)
  target_include_directories(test_task_no_heap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(test_task_no_heap PRIVATE ${CALIB_WARNINGS})
  add_test(NAME task.no_heap_in_task_steps COMMAND test_task_no_heap)
  set_tests_properties(task.no_heap_in_task_steps PROPERTIES TIMEOUT 300 LABELS task)
endif()
if(CALIB_TEST_SET STREQUAL "product")  # tests/CMakeLists.txt
  return()
endif()

add_executable(test_task
  test_ring_buffer.cpp
  test_interpolation.cpp
  test_calibration_task.cpp
  test_task_e2e.cpp
  test_task_counters.cpp
  test_task_recovery.cpp
)
target_link_libraries(test_task PRIVATE calib_task GTest::gtest_main)
target_include_directories(test_task PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(test_task PRIVATE ${CALIB_WARNINGS})
gtest_discover_tests(test_task DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS task)
