# Ground tool tests: one binary; every test_*.cpp here is part of it.
file(GLOB GROUND_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(test_ground ${GROUND_TEST_SOURCES})
# Dense reference solves and Monte Carlo loops in the test code itself (tests/CMakeLists.txt).
calib_test_optimised(test_ground)
target_link_libraries(test_ground PRIVATE calib_ground GTest::gtest_main)
# tests/e2e/process.hpp: child processes with an argument vector (no shell)
target_include_directories(test_ground PRIVATE ${CMAKE_SOURCE_DIR}/tests/e2e)
target_compile_options(test_ground PRIVATE ${CALIB_WARNINGS})
target_compile_definitions(test_ground PRIVATE CALIB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/sim/scenarios"
                                               CALIB_EXAMPLE_DATA_DIR="${CMAKE_SOURCE_DIR}/data/example")
gtest_discover_tests(test_ground DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS ground)
