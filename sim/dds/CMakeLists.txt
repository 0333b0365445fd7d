# calib-sim: the simulator as a DDS process, and calib_sil, the definition of
# "the variant a SIL run plays" shared with the end-to-end tests and the
# latency benchmark. Not flight code (exceptions and heap allowed).
find_package(CycloneDDS REQUIRED)
find_package(CLI11 REQUIRED)

add_library(calib_sil STATIC sil_run.cpp lockstep_player.cpp operator_process.cpp)
calib_public_headers(calib_sil sim/dds)
target_link_libraries(calib_sil PUBLIC calib_sim calib_dds)
target_compile_options(calib_sil PRIVATE ${CALIB_WARNINGS})

add_executable(calib-sim calib_sim_main.cpp)
target_link_libraries(calib-sim PRIVATE calib_sil CLI11::CLI11)
target_compile_options(calib-sim PRIVATE ${CALIB_WARNINGS})
