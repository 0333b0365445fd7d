# calib-task: the flight calibration task as a DDS process. Flight rules
# (-fno-exceptions -fno-rtti) for the node library and the executable.
find_package(ZLIB REQUIRED)  # crc32 of the checkpoint file
add_library(calib_task_node STATIC task_node.cpp checkpoint_store.cpp heap_reservation.cpp)
calib_public_headers(calib_task_node app)
target_link_libraries(calib_task_node PUBLIC calib_dds calib_task PRIVATE ZLIB::ZLIB)
target_compile_options(calib_task_node PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})

add_executable(calib-task calib_task_main.cpp)
target_link_libraries(calib-task PRIVATE calib_task_node)
target_compile_options(calib-task PRIVATE ${CALIB_FSW_FLAGS} ${CALIB_WARNINGS})
