# cmake --install: the programs, the flight libraries a consumer links
# (calib::core, calib::task, calib::common) with their headers under
# include/calib/, the CMake package (find_package(calib)), a pkg-config file,
# the DDS config profiles, the scenarios and the docs (the man pages:
# cmake/man_pages.cmake). Programs find the config
# and scenarios relative to their own location (calib/common/build_info.hpp).
include(CMakePackageConfigHelpers)
set(CALIB_DOCDIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/calib)  # the package is calib, not the CMake project name

set(CALIB_EXPORTED calib_core calib_task calib_common)
set_target_properties(calib_core PROPERTIES EXPORT_NAME core)
set_target_properties(calib_task PROPERTIES EXPORT_NAME task)
set_target_properties(calib_common PROPERTIES EXPORT_NAME common)
add_library(calib::core ALIAS calib_core)
add_library(calib::task ALIAS calib_task)
add_library(calib::common ALIAS calib_common)

foreach(t IN LISTS CALIB_EXPORTED)
  get_target_property(headers ${t} CALIB_HEADERS)
  get_target_property(prefix ${t} CALIB_HEADER_PREFIX)
  install(FILES ${headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/calib/${prefix} COMPONENT dev)
endforeach()
install(TARGETS ${CALIB_EXPORTED} EXPORT calibTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
set(CALIB_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/calib)
install(EXPORT calibTargets NAMESPACE calib:: DESTINATION ${CALIB_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/calibConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/generated/calibConfig.cmake
                              INSTALL_DESTINATION ${CALIB_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/generated/calibConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/generated/calibConfig.cmake ${CMAKE_BINARY_DIR}/generated/calibConfigVersion.cmake
        DESTINATION ${CALIB_CMAKE_DIR} COMPONENT dev)
file(RELATIVE_PATH CALIB_PC_PREFIX_REL ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(${CMAKE_CURRENT_LIST_DIR}/calib.pc.in ${CMAKE_BINARY_DIR}/generated/calib.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/generated/calib.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)

install(TARGETS calib-task calib-sim calib-ground RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CMAKE_SOURCE_DIR}/config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/calib/config)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/sim/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/calib/scenarios
        FILES_MATCHING PATTERN "*.toml")
install(DIRECTORY ${CMAKE_SOURCE_DIR}/docs/ DESTINATION ${CALIB_DOCDIR})
install(FILES ${CMAKE_SOURCE_DIR}/README.md ${CMAKE_SOURCE_DIR}/LICENSE ${CMAKE_SOURCE_DIR}/CHANGELOG.md
        DESTINATION ${CALIB_DOCDIR})
