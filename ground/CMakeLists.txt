# The ground segment: batch estimators, bound, geo-referencing, Monte Carlo,
# paper tables, and the calib-ground command line.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres REQUIRED)

add_library(calib_ground STATIC
  calibration_data.cpp
  known_marker_lsq.cpp
  georeference.cpp
  onboard_replay.cpp
  monte_carlo.cpp
  experiment.cpp
  paper_reference.cpp
  report.cpp
  plot.cpp
  unknown_markers.cpp
  bundle_adjustment.cpp
  unknown_experiment.cpp
  dataset_solve.cpp
  provenance.cpp
  fault_campaign.cpp
  tracking_smoother.cpp
  tracking_score.cpp
  tracking_campaign.cpp
)
calib_public_headers(calib_ground ground)
target_link_libraries(calib_ground PUBLIC calib_core calib_task calib_sim calib_common nlohmann_json::nlohmann_json Threads::Threads)
target_link_libraries(calib_ground PRIVATE Ceres::ceres)
target_compile_options(calib_ground PRIVATE ${CALIB_WARNINGS})

add_executable(calib-ground main.cpp)
target_link_libraries(calib-ground PRIVATE calib_ground calib_common CLI11::CLI11)

# The DDS monitor/logger (ground/dds) registers its subcommand when present.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dds/CMakeLists.txt)
  add_subdirectory(dds)
  target_link_libraries(calib-ground PRIVATE calib_ground_dds)
  target_compile_definitions(calib-ground PRIVATE CALIB_HAVE_MONITOR=1)
endif()
