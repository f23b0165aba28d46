# Boundary defects found with the lab tools: trigger-line faults (readout
# resync) and the command-line tools' argument and output-path checks.
qfusion_add_test(platform_resync_tests
  SOURCES test_readout_resync.cpp
  LIBS qfusion::protocol
  LABELS platform unit)

qfusion_add_test(platform_boundary_tests
  SOURCES test_trigger_resync.cpp test_config_boundary.cpp
  LIBS qfusion::protocol qfusion::daemon_config qfusion::daemon_sim qfusion::sim qfusion_test_support
  LABELS platform integration)
target_compile_definitions(platform_boundary_tests PRIVATE
  QFUSION_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml")

# The tools' argument and output-path checks (cli_boundary_test.cmake).
if(TARGET qfusiond AND TARGET qfusion-replay AND TARGET qfusion-sim-record AND TARGET qfusion-sim-feed)
  string(REPLACE ";" "|" _qf_cli_emu "${CMAKE_CROSSCOMPILING_EMULATOR}")
  foreach(case config_dir stats_path duration replay_nothing)
    add_test(NAME platform_cli_${case}
             COMMAND ${CMAKE_COMMAND} -DCASE=${case}
                     -DQFUSIOND=$<TARGET_FILE:qfusiond> -DREPLAY=$<TARGET_FILE:qfusion-replay>
                     -DSIM_RECORD=$<TARGET_FILE:qfusion-sim-record> -DSIM_FEED=$<TARGET_FILE:qfusion-sim-feed>
                     "-DEMULATOR=${_qf_cli_emu}"
                     -DCONFIG=${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_${case}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_boundary_test.cmake)
    set_tests_properties(platform_cli_${case} PROPERTIES LABELS "platform;cli")
  endforeach()
endif()
