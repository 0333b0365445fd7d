# Tests of the calibration task (fsw/task). Label: task.
calib_no_heap_test(test_task_no_heap test_task_no_heap.cpp task.no_heap_in_task_steps 300 task calib_task)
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
