# Attacks on the DDS Security profile (label security; docs/security.md): the
# three processes over loopback DDS with a test PKI that the fixture
# security.make_pki makes into the build directory (no key is checked in).
# Each test has its own domain ids and discovery tag; every wait is bounded
# and CTest's TIMEOUT is a second bound.
find_package(nlohmann_json 3 REQUIRED)

set(CALIB_SECURITY_PKI ${CMAKE_CURRENT_BINARY_DIR}/pki)
add_test(NAME security.make_pki COMMAND bash ${CMAKE_SOURCE_DIR}/tools/security/make_test_pki.sh ${CALIB_SECURITY_PKI})
set_tests_properties(security.make_pki PROPERTIES FIXTURES_SETUP security_pki LABELS security TIMEOUT 60)

add_executable(test_security test_security.cpp)
target_link_libraries(test_security PRIVATE calib_sil calib_dds GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(test_security PRIVATE ${CMAKE_SOURCE_DIR}/tests/e2e)
target_compile_definitions(test_security PRIVATE
  CALIB_TASK_EXE="$<TARGET_FILE:calib-task>"
  CALIB_SIM_EXE="$<TARGET_FILE:calib-sim>"
  CALIB_GROUND_EXE="$<TARGET_FILE:calib-ground>"
  CALIB_SECURITY_PKI_DIR="${CALIB_SECURITY_PKI}"
  CALIB_SECURITY_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/out")
target_compile_options(test_security PRIVATE ${CALIB_WARNINGS})
add_dependencies(test_security calib-task calib-sim calib-ground)
gtest_discover_tests(test_security
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "security."
  PROPERTIES
    TIMEOUT 240
    LABELS security
    FIXTURES_REQUIRED security_pki
    ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")
