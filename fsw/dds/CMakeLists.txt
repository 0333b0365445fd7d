# The DDS adapter of the flight code: RAII entities, QoS (one place), the node
# skeleton (ports, bounded drain, clock), the inputs' wire table, topic <->
# core conversions, the lock-step protocol's constants, the loopback config
# environment and signal handling for waitset loops. Flight rules apply
# (-fno-exceptions -fno-rtti); sim and ground link it too.
find_package(CycloneDDS REQUIRED)
find_package(Threads REQUIRED)

add_library(calib_dds STATIC
  topics.cpp
  qos.cpp
  convert.cpp
  environment.cpp
  signals.cpp
  node.cpp
)
calib_public_headers(calib_dds dds)
target_link_libraries(calib_dds PUBLIC calib_idl calib_task calib_core calib_common CycloneDDS::ddsc Threads::Threads)
target_compile_options(calib_dds PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})
