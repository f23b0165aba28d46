# Configuration tests (platform/config).
qfusion_add_test(platform_config_tests
  SOURCES test_config_sections.cpp test_config_errors.cpp test_config_names.cpp test_config_fd.cpp
          test_datasheet_units.cpp
  LIBS qfusion::daemon_config qfusion::daemon_sim
  LABELS platform unit)
target_compile_definitions(platform_config_tests PRIVATE
  QFUSION_EXAMPLE_CONFIG="${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml")
