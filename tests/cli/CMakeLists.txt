# The command lines of the three programs (label cli): bad values refused
# with exit code 2 and the option named.
add_test(NAME cli.bad_values_are_refused
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad_values.sh
          $<TARGET_FILE:calib-task> $<TARGET_FILE:calib-sim> $<TARGET_FILE:calib-ground>)
set_tests_properties(cli.bad_values_are_refused PROPERTIES TIMEOUT 120 LABELS cli)

# Malformed data sets: calib-ground solve exits 1 with file:line:column (docs/data-format.md).
add_test(NAME cli.dataset_errors_exit_nonzero
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dataset_errors.sh $<TARGET_FILE:calib-ground>
          ${PROJECT_SOURCE_DIR}/data/example/table3)
set_tests_properties(cli.dataset_errors_exit_nonzero PROPERTIES TIMEOUT 120 LABELS cli)

# One output convention (--out DIR, fixed names) and every file's provenance.
add_test(NAME cli.outputs_and_provenance
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/outputs.sh $<TARGET_FILE:calib-ground> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.outputs_and_provenance PROPERTIES TIMEOUT 180 LABELS cli
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# docs/analysis.md's gnuplot and Python examples on a fresh Monte Carlo and SIL demo (DDS domain 97).
add_test(NAME tools.analysis_examples
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/analysis_examples.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(tools.analysis_examples PROPERTIES TIMEOUT 300 LABELS tools
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_SOURCE_DIR}/config/cyclonedds.xml")

# calib-ground campaign (docs/tracking.md): a two-revolution smoke run, every row and file, a bad key.
add_test(NAME cli.campaign_smoke
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/campaign.sh $<TARGET_FILE:calib-ground> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.campaign_smoke PROPERTIES TIMEOUT 300 LABELS cli)
# calib-ground faults, and [faults] applied (convergence) or refused (paper, montecarlo, export).
add_test(NAME cli.fault_campaign_and_faulted_scenarios
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults.sh $<TARGET_FILE:calib-ground> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.fault_campaign_and_faulted_scenarios PROPERTIES TIMEOUT 300 LABELS cli)
