# qfusiond's configuration: TOML (toml++) -> DaemonConfig, every key validated.
find_package(tomlplusplus REQUIRED)
add_library(qfusion_daemon_config STATIC
  src/daemon_config.cpp     # the document, section order, cross-section checks
  src/toml_reader.cpp       # key-by-key TOML reader (types, ranges, unknown keys)
  src/engine_section.cpp
  src/can_section.cpp
  src/gpio_section.cpp
  src/runtime_sections.cpp  # loop, realtime, paths, recording
  src/sim_section.cpp
  src/datasheet_units.cpp   # datasheet terms -> model parameters (pure functions)
  src/datasheet_terms.cpp   # the datasheet-unit keys of a parameter, one at most
)
add_library(qfusion::daemon_config ALIAS qfusion_daemon_config)
target_include_directories(qfusion_daemon_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_daemon_config
  PUBLIC qfusion::protocol qfusion::core
  PRIVATE tomlplusplus::tomlplusplus qfusion::warnings)

# The simulated backend's scenario from the same file.
add_library(qfusion_daemon_sim STATIC src/sim_scenario.cpp)
add_library(qfusion::daemon_sim ALIAS qfusion_daemon_sim)
target_link_libraries(qfusion_daemon_sim PUBLIC qfusion::daemon_config qfusion::sim_model PRIVATE qfusion::warnings)
