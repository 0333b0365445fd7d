# Tests of the DDS adapter and of calib-task's node (label dds). In-process
# Cyclone with the repository's loopback config, a domain per test and a
# discovery tag per test process.
add_executable(test_dds test_dds.cpp)
target_link_libraries(test_dds PRIVATE calib_dds calib_sil calib_ground GTest::gtest_main)
target_compile_options(test_dds PRIVATE ${CALIB_WARNINGS})
gtest_discover_tests(test_dds
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "dds."
  PROPERTIES
    TIMEOUT 60
    LABELS dds
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# Replaces the global allocation functions (and interposes malloc), so it is
# its own executable; not in a sanitizer build, whose runtime owns them.
if(NOT CALIB_SANITIZE AND NOT CALIB_FUZZ)
  add_executable(test_task_node_no_heap test_task_node_no_heap.cpp)
  target_link_libraries(test_task_node_no_heap PRIVATE calib_task_node calib_sil calib_ground GTest::gtest_main)
  target_compile_options(test_task_node_no_heap PRIVATE ${CALIB_WARNINGS})
  add_test(NAME dds.task_node_no_heap_in_loop COMMAND test_task_node_no_heap)
  set_tests_properties(dds.task_node_no_heap_in_loop PROPERTIES
    TIMEOUT 120
    LABELS dds
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")
endif()

# The QoS, config, health and estimate tables checked whole (label dds).
add_executable(test_dds_tables test_tables.cpp)
target_link_libraries(test_dds_tables PRIVATE calib_dds GTest::gtest_main)
target_compile_options(test_dds_tables PRIVATE ${CALIB_WARNINGS})
gtest_discover_tests(test_dds_tables
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "dds."
  PROPERTIES
    TIMEOUT 60
    LABELS dds
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# Every link rejection reason with its exact count, a whole run with a rogue
# participant, and the monitor's writer checks (docs/dds.md "Rogue writers").
add_executable(test_rogue test_rogue.cpp)
target_link_libraries(test_rogue PRIVATE calib_task_node calib_sil calib_ground calib_ground_dds GTest::gtest_main)
target_compile_options(test_rogue PRIVATE ${CALIB_WARNINGS})
gtest_discover_tests(test_rogue
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "dds."
  PROPERTIES
    TIMEOUT 60
    LABELS dds
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# calib-task's checkpoint file and the node's refusals (label dds).
add_executable(test_checkpoint test_checkpoint.cpp)
target_link_libraries(test_checkpoint PRIVATE calib_task_node GTest::gtest_main)
target_compile_options(test_checkpoint PRIVATE ${CALIB_WARNINGS})
gtest_discover_tests(test_checkpoint
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "dds."
  PROPERTIES
    TIMEOUT 60
    LABELS dds
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")
