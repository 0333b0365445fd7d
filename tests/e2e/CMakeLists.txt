# End-to-end tests of the SIL rig (label e2e): the three processes over
# loopback DDS. Each test has its own domain id and discovery tag; every wait
# is bounded and CTest's TIMEOUT is a second bound.
find_package(nlohmann_json 3 REQUIRED)

add_executable(test_e2e test_sil_e2e.cpp)
target_link_libraries(test_e2e PRIVATE calib_sil calib_ground calib_dds GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(test_e2e PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(test_e2e PRIVATE
  CALIB_TASK_EXE="$<TARGET_FILE:calib-task>"
  CALIB_SIM_EXE="$<TARGET_FILE:calib-sim>"
  CALIB_GROUND_EXE="$<TARGET_FILE:calib-ground>"
  CALIB_E2E_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/out"
  CALIB_EXAMPLE_DATA_DIR="${PROJECT_SOURCE_DIR}/data/example")
target_compile_options(test_e2e PRIVATE ${CALIB_WARNINGS})
add_dependencies(test_e2e calib-task calib-sim calib-ground)
gtest_discover_tests(test_e2e
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "e2e."
  PROPERTIES
    TIMEOUT 120
    LABELS e2e
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# calib-ground record: the recorder's logic in-process, and record -> replay over
# DDS bit-identical to the live run (docs/data-format.md "Recording a rig run").
add_executable(test_record test_record.cpp)
target_link_libraries(test_record PRIVATE calib_ground_dds calib_sil calib_ground calib_dds GTest::gtest_main)
target_include_directories(test_record PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(test_record PRIVATE
  CALIB_TASK_EXE="$<TARGET_FILE:calib-task>"
  CALIB_SIM_EXE="$<TARGET_FILE:calib-sim>"
  CALIB_GROUND_EXE="$<TARGET_FILE:calib-ground>"
  CALIB_E2E_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/out")
target_compile_options(test_record PRIVATE ${CALIB_WARNINGS})
add_dependencies(test_record calib-task calib-sim calib-ground)
gtest_discover_tests(test_record
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "e2e."
  PROPERTIES
    TIMEOUT 120
    LABELS e2e
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")
