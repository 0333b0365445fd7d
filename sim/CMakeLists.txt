# The simulator library: orbit, Earth orientation, areas and markers, attitude
# guidance, sensor models, scenario files. Not flight code: exceptions and heap
# are allowed; every formula shared with the flight code comes from calib_core.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
# libcrypto: SHA-256 of scenario files (digest.cpp), the same OpenSSL the DDS layer links.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

add_library(calib_sim STATIC
  config.cpp
  scenario.cpp
  orbit.cpp
  earth.cpp
  area.cpp
  guidance.cpp
  pass.cpp
  sensors.cpp
  simulator.cpp
  sensor_noise.cpp
  cli_checks.cpp
  dataset.cpp
  digest.cpp
  faults.cpp
  motion.cpp
)
calib_public_headers(calib_sim sim)
target_include_directories(calib_sim SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(calib_sim
  PUBLIC calib_core calib_task CLI11::CLI11
  PRIVATE ${GeographicLib_LIBRARIES} tomlplusplus::tomlplusplus OpenSSL::Crypto)
target_compile_options(calib_sim PRIVATE ${CALIB_WARNINGS})
