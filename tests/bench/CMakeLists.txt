# Google Benchmark: speed is measured here, never asserted in unit tests.
find_package(benchmark REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE calib_core benchmark::benchmark)
target_include_directories(bench_core PRIVATE ${CMAKE_SOURCE_DIR}/tests/core)
