# A project of another team: links the installed flight core and task through
# find_package(calib) and nothing else (Eigen and ERFA come with the package).
cmake_minimum_required(VERSION 3.25)
project(calib_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(calib 0.2 REQUIRED)
add_executable(one_update main.cpp)
target_link_libraries(one_update PRIVATE calib::core calib::task calib::common)
