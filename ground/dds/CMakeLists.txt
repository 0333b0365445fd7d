# calib-ground monitor (the DDS monitor / logger of the SIL rig) and calib-ground
# record (the recorder of a rig run as a data set).
find_package(CycloneDDS REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(calib_ground_dds STATIC monitor.cpp monitor_command.cpp recorder.cpp recorder_command.cpp
  recorder_run.cpp)
calib_public_headers(calib_ground_dds ground/dds)
target_link_libraries(calib_ground_dds PUBLIC calib_ground calib_dds CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(calib_ground_dds PRIVATE ${CALIB_WARNINGS})
