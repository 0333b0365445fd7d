# Google Benchmark: speed is measured here, never asserted in unit tests.
find_package(benchmark REQUIRED)
add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE calib_core calib_task calib_sim benchmark::benchmark)
target_include_directories(bench_core PRIVATE ${CMAKE_SOURCE_DIR}/tests/core)

# Latency over loopback DDS: calib-task spawned, the sim side in-process, and
# Cyclone's ddsperf ping/pong as the reference (docs/dds.md); with
# CALIB_DDS_SECURITY=PKI_DIR the secure profile (docs/security.md, "Cost").
find_program(CALIB_DDSPERF ddsperf)
add_executable(bench_dds_latency bench_dds_latency.cpp)
target_link_libraries(bench_dds_latency PRIVATE calib_sil calib_ground calib_dds benchmark::benchmark)
target_include_directories(bench_dds_latency PRIVATE ${CMAKE_SOURCE_DIR}/tests/e2e)
target_compile_definitions(bench_dds_latency PRIVATE CALIB_TASK_EXE="$<TARGET_FILE:calib-task>"
  CALIB_SIM_EXE="$<TARGET_FILE:calib-sim>")
if(CALIB_DDSPERF)
  target_compile_definitions(bench_dds_latency PRIVATE CALIB_DDSPERF_EXE="${CALIB_DDSPERF}")
endif()
add_dependencies(bench_dds_latency calib-task calib-sim)

# The weighted batch of known markers (docs/performance.md, "Campaigns"); CTest
# runs it once, briefly, as a smoke test (no thresholds).
add_executable(bench_batch bench_batch.cpp)
target_link_libraries(bench_batch PRIVATE calib_ground calib_sim benchmark::benchmark)
target_compile_options(bench_batch PRIVATE ${CALIB_WARNINGS})
target_compile_definitions(bench_batch PRIVATE CALIB_SCENARIO_DIR="${CMAKE_SOURCE_DIR}/sim/scenarios")
add_test(NAME bench.batch COMMAND bench_batch --benchmark_min_time=0.01)
set_tests_properties(bench.batch PROPERTIES LABELS bench TIMEOUT 120)

# The task in-process: tick times by kind with their tails, sizeof and the
# stack high-water mark of a whole run (docs/performance.md).
add_executable(bench_task bench_task.cpp)
target_link_libraries(bench_task PRIVATE calib_sil calib_ground benchmark::benchmark)

# CI runs each benchmark once as a smoke test (no thresholds). The DDS latency
# benchmark needs minutes: label bench_long, which .ci/test leaves out.
add_test(NAME bench.core COMMAND bench_core --benchmark_min_time=0.01)
add_test(NAME bench.task COMMAND bench_task --benchmark_min_time=0.01)
set_tests_properties(bench.core bench.task PROPERTIES LABELS bench)
add_test(NAME bench.dds_latency COMMAND bench_dds_latency)
set_tests_properties(bench.dds_latency PROPERTIES LABELS bench_long ENVIRONMENT
  "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# The DDS path cut into its parts from the latency trace of both processes
# (docs/performance.md "DDS path breakdown"); minutes: bench_long.
add_executable(bench_dds_breakdown bench_dds_breakdown.cpp)
target_link_libraries(bench_dds_breakdown PRIVATE calib_sil calib_dds)
target_include_directories(bench_dds_breakdown PRIVATE ${CMAKE_SOURCE_DIR}/tests/e2e)
target_compile_options(bench_dds_breakdown PRIVATE ${CALIB_WARNINGS})
target_compile_definitions(bench_dds_breakdown PRIVATE CALIB_TASK_EXE="$<TARGET_FILE:calib-task>"
  CALIB_SIM_EXE="$<TARGET_FILE:calib-sim>")
add_dependencies(bench_dds_breakdown calib-task calib-sim)
add_test(NAME bench.dds_breakdown COMMAND bench_dds_breakdown --runs 1)
set_tests_properties(bench.dds_breakdown PROPERTIES LABELS bench_long TIMEOUT 300 ENVIRONMENT
  "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")
