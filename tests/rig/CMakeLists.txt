# The DDS configuration profiles (label rig): the refusal of an unreadable
# config, in-process and by every program, and the two-host rig in network
# namespaces (docs/rig.md). The rig test needs root (CAP_NET_ADMIN) and is
# skipped with a message elsewhere.
add_executable(test_dds_environment test_environment.cpp)
target_link_libraries(test_dds_environment PRIVATE calib_dds GTest::gtest_main)
target_compile_options(test_dds_environment PRIVATE ${CALIB_WARNINGS})
target_compile_definitions(test_dds_environment PRIVATE CALIB_RIG_PROFILE="${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-rig.xml")
gtest_discover_tests(test_dds_environment
  DISCOVERY_TIMEOUT 60
  TEST_PREFIX "rig."
  PROPERTIES TIMEOUT 60 LABELS rig)

add_test(NAME rig.programs_refuse_an_unreadable_config
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/refuse_config.sh
          $<TARGET_FILE:calib-task> $<TARGET_FILE:calib-sim> $<TARGET_FILE:calib-ground>)
set_tests_properties(rig.programs_refuse_an_unreadable_config PROPERTIES TIMEOUT 60 LABELS rig)

add_test(NAME rig.two_host_plain
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/two_host.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/two_host_plain)
set_tests_properties(rig.two_host_plain PROPERTIES TIMEOUT 300 LABELS rig SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# The same rig with DDS Security on every process (the PKI of the security tests).
add_test(NAME rig.two_host_secure
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/two_host.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/two_host_secure
          ${CMAKE_BINARY_DIR}/tests/security/pki)
set_tests_properties(rig.two_host_secure PROPERTIES TIMEOUT 300 LABELS rig SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
  FIXTURES_REQUIRED security_pki)
