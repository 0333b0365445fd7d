# The flight core: geometry, camera model, measurement models, observer and the
# onboard update. Eigen (fixed-size only) and ERFA; no DDS, no heap, no exceptions.
add_library(calib_core STATIC
  core/rotations.cpp
  core/camera.cpp
  core/measurement.cpp
  core/onboard_calibrator.cpp
  core/earth_orientation.cpp
)
calib_public_headers(calib_core core ${CMAKE_CURRENT_SOURCE_DIR}/core)
target_link_libraries(calib_core PUBLIC Eigen3::Eigen PkgConfig::ERFA)
target_compile_options(calib_core PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})

foreach(dir common task dds app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
