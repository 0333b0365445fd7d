# Tests of the DDS adapter and of calib-task's node (label dds). In-process
# Cyclone with the repository's loopback config, a domain per test and a
# discovery tag per test process.
set(CALIB_DDS_TEST_ENV "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# One GoogleTest executable of this label: calib_dds_test(TARGET SOURCE LIBRARY...).
function(calib_dds_test target source)
  add_executable(${target} ${source})
  target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest_main)
  target_compile_options(${target} PRIVATE ${CALIB_WARNINGS})
  gtest_discover_tests(${target}
    DISCOVERY_TIMEOUT 60
    TEST_PREFIX "dds."
    PROPERTIES TIMEOUT 60 LABELS dds ENVIRONMENT "${CALIB_DDS_TEST_ENV}")
endfunction()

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
    ENVIRONMENT "${CALIB_DDS_TEST_ENV}")
  # calib-task's reserved heap (fsw/app/heap_reservation.hpp): glibc's malloc only.
  add_executable(test_heap_reservation test_heap_reservation.cpp)
  target_link_libraries(test_heap_reservation PRIVATE calib_task_node GTest::gtest_main)
  target_compile_options(test_heap_reservation PRIVATE ${CALIB_WARNINGS})
  gtest_discover_tests(test_heap_reservation TEST_PREFIX "dds." PROPERTIES TIMEOUT 30 LABELS dds)
endif()
if(CALIB_TEST_SET STREQUAL "product")  # tests/CMakeLists.txt
  return()
endif()

calib_dds_test(test_dds test_dds.cpp calib_dds calib_sil calib_ground)

# The QoS, config, health and estimate tables checked whole.
calib_dds_test(test_dds_tables test_tables.cpp calib_dds)

# Every link rejection reason with its exact count, a whole run with a rogue
# participant, and the monitor's writer checks (docs/dds.md "Rogue writers").
calib_dds_test(test_rogue test_rogue.cpp calib_task_node calib_sil calib_ground calib_ground_dds)

# calib-task's checkpoint file and the node's refusals.
calib_dds_test(test_checkpoint test_checkpoint.cpp calib_task_node)

# The latency trace and the DDS path breakdown built from it (tests/bench/breakdown.hpp).
calib_dds_test(test_trace test_trace.cpp calib_dds)
target_include_directories(test_trace PRIVATE ${CMAKE_SOURCE_DIR}/tests/bench)
