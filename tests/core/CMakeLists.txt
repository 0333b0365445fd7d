calib_no_heap_test(test_core_no_heap test_no_heap.cpp core.no_heap_in_onboard_update 120 core calib_core calib_sim)
if(CALIB_TEST_SET STREQUAL "product")  # tests/CMakeLists.txt
  return()
endif()

add_executable(test_core
  test_rotations.cpp
  test_camera.cpp
  test_measurement.cpp
  test_pair_angle.cpp
  test_fuzzy_observer.cpp
  test_onboard_calibrator.cpp
  test_earth_orientation.cpp
  test_references.cpp
  test_counters.cpp
  test_boundaries.cpp
  test_time_model.cpp
  test_motion_states.cpp
)
# calib_sim for the portable RNG (sim/random.hpp, header-only) the property tests draw from.
target_link_libraries(test_core PRIVATE calib_core calib_sim GTest::gtest_main)
target_compile_options(test_core PRIVATE ${CALIB_WARNINGS})
gtest_discover_tests(test_core DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS core)
