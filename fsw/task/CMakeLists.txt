# The calibration task: sensor buffers, interpolation, input checks, the onboard
# update per marker, health. DDS-free (fsw/dds wraps it); fixed allocation.
add_library(calib_task STATIC
  interpolation.cpp
  calibration_task.cpp
  onboard_settings.cpp
)
calib_public_headers(calib_task task)
target_link_libraries(calib_task PUBLIC calib_core)
target_compile_options(calib_task PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})
