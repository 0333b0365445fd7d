# Build information every program and report carries: version, git state, the
# data directory (config profiles, scenarios) found relative to the program.
# Flight rules apply (calib-task links it).
set(CALIB_VERSION_SOURCE ${CMAKE_BINARY_DIR}/generated/version_info.cpp)
add_custom_target(calib_version_info
  COMMAND ${CMAKE_COMMAND} -DSRC_DIR=${CMAKE_SOURCE_DIR} -DOUT=${CALIB_VERSION_SOURCE}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/write_version.cmake
  BYPRODUCTS ${CALIB_VERSION_SOURCE}
  COMMENT "version ${PROJECT_VERSION} + git describe")
add_library(calib_common STATIC data_dir.cpp ${CALIB_VERSION_SOURCE})
add_dependencies(calib_common calib_version_info)
calib_public_headers(calib_common common)
file(RELATIVE_PATH CALIB_INSTALL_DATA_REL ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/calib)
target_compile_definitions(calib_common PRIVATE
  CALIB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  CALIB_INSTALL_DATA_REL="${CALIB_INSTALL_DATA_REL}")
target_compile_options(calib_common PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})
