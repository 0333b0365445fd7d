# The DDS adapter of the flight code: RAII entities, QoS (one place), the node
# skeleton (ports, bounded drain, clock), the inputs' wire table, topic <->
# core conversions, the lock-step protocol's constants, the loopback config
# environment, signal handling for waitset loops and the DDS Security profile. Flight rules apply
# (-fno-exceptions -fno-rtti); sim and ground link it too.
find_package(CycloneDDS REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

add_library(calib_dds STATIC
  topics.cpp
  qos.cpp
  convert.cpp
  environment.cpp
  signals.cpp
  node.cpp
  security.cpp
  trace.cpp
)
calib_public_headers(calib_dds dds)
target_link_libraries(calib_dds PUBLIC calib_idl calib_task calib_core calib_common CycloneDDS::ddsc Threads::Threads)
target_link_libraries(calib_dds PRIVATE OpenSSL::Crypto)
target_compile_options(calib_dds PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})
# DDS Security (security.cpp): Cyclone's builtin plugins by absolute file name.
target_compile_definitions(calib_dds PRIVATE
  CALIB_DDS_SECURITY_AUTH_LIB="$<TARGET_FILE:CycloneDDS::dds_security_auth>"
  CALIB_DDS_SECURITY_CRYPTO_LIB="$<TARGET_FILE:CycloneDDS::dds_security_crypto>"
  CALIB_DDS_SECURITY_AC_LIB="$<TARGET_FILE:CycloneDDS::dds_security_ac>")
