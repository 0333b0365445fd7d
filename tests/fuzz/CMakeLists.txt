# Fuzz harnesses (label fuzz; docs/testing.md "Fuzzing"). In every build each
# harness is also linked with replay_main.cpp and replays its checked-in corpus
# (corpus/<name>/) as a CTest test. Configured with -DCALIB_FUZZ=ON (clang),
# they are libFuzzer fuzzers with AddressSanitizer and UBSan instead:
#   bash tools/fuzz.sh task_inputs 300      (build-fuzz/, 300 s)
set(CALIB_FUZZ_HARNESSES task_inputs dds_messages scenario dataset)
set(fuzz_libs_task_inputs calib_sim calib_task)
set(fuzz_libs_dds_messages calib_dds calib_task)
set(fuzz_libs_scenario calib_sim)
set(fuzz_libs_dataset calib_sim)

foreach(h ${CALIB_FUZZ_HARNESSES})
  if(CALIB_FUZZ)
    add_executable(fuzz_${h} fuzz_${h}.cpp)
    target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${h} fuzz_${h}.cpp replay_main.cpp)
    add_test(NAME fuzz.${h}_corpus COMMAND fuzz_${h} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h})
    set_tests_properties(fuzz.${h}_corpus PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
  target_link_libraries(fuzz_${h} PRIVATE ${fuzz_libs_${h}})
  target_compile_options(fuzz_${h} PRIVATE ${CALIB_WARNINGS})
  target_compile_definitions(fuzz_${h} PRIVATE CALIB_FUZZ_SCENARIO="${CMAKE_SOURCE_DIR}/sim/scenarios/table3.toml"
                                                CALIB_FUZZ_DATASET="${CMAKE_SOURCE_DIR}/data/example/table3")
endforeach()

# The seed of corpus/dds_messages (a real run's messages), remade by hand.
if(NOT CALIB_FUZZ)
  add_executable(make_dds_seed make_dds_seed.cpp)
  target_link_libraries(make_dds_seed PRIVATE calib_dds calib_sim)
  target_compile_options(make_dds_seed PRIVATE ${CALIB_WARNINGS})
  target_compile_definitions(make_dds_seed PRIVATE CALIB_FUZZ_SCENARIO="${CMAKE_SOURCE_DIR}/sim/scenarios/table3.toml")
endif()
