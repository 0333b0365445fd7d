add_executable(test_sim
  test_random.cpp
  test_orbit.cpp
  test_area.cpp
  test_scenario.cpp
  test_simulator.cpp
  test_sensor_statistics.cpp
  test_dataset.cpp
  test_faults.cpp
  test_motion.cpp
)
target_link_libraries(test_sim PRIVATE calib_sim GTest::gtest_main)
target_compile_options(test_sim PRIVATE ${CALIB_WARNINGS})
target_compile_definitions(test_sim PRIVATE
  CALIB_SIM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/sim/scenarios"
  CALIB_EXAMPLE_DATA_DIR="${PROJECT_SOURCE_DIR}/data/example")
gtest_discover_tests(test_sim DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS sim)
