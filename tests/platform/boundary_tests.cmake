# Boundary defects found with the lab tools: trigger-line faults (readout
# resync) and the command-line tools' argument and output-path checks.
qfusion_add_test(platform_resync_tests
  SOURCES test_readout_resync.cpp
  LIBS qfusion::protocol
  LABELS platform unit)

qfusion_add_test(platform_boundary_tests
  SOURCES test_trigger_resync.cpp
  LIBS qfusion::protocol qfusion::daemon_config qfusion::daemon_sim qfusion::sim qfusion_test_support
  LABELS platform integration)
target_compile_definitions(platform_boundary_tests PRIVATE
  QFUSION_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml")

