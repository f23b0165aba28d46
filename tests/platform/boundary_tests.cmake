# Boundary defects found with the lab tools: trigger-line faults (readout
# resync) and the command-line tools' argument and output-path checks.
qfusion_add_test(platform_resync_tests
  SOURCES test_readout_resync.cpp
  LIBS qfusion::protocol
  LABELS platform unit)

qfusion_add_test(platform_boundary_tests
  SOURCES test_trigger_resync.cpp test_config_boundary.cpp
  LIBS qfusion::pipeline qfusion::protocol qfusion::daemon_config qfusion::daemon_sim qfusion::sim_model qfusion_test_support
  LABELS platform integration)
target_compile_definitions(platform_boundary_tests PRIVATE
  QFUSION_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml")

# The tools' argument and output-path checks (cli_boundary_test.cmake).
if(TARGET qfusiond AND TARGET qfusion-replay AND TARGET qfusion-sim-record AND TARGET qfusion-sim-feed)
  string(REPLACE ";" "|" _qf_cli_emu "${CMAKE_CROSSCOMPILING_EMULATOR}")
  # qfusiond runs natively only (as in privilege_tests.cmake: under qemu-user
  # its capability drop would test the emulator); the replay case runs everywhere.
  set(_qf_cli_cases replay_nothing)
  if(NOT CMAKE_CROSSCOMPILING)
    list(APPEND _qf_cli_cases config_dir stats_path duration)
  endif()
  foreach(case ${_qf_cli_cases})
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
