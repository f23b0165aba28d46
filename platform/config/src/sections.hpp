// The sections of the daemon's configuration, one reader each (the files
// named below); parse_config (daemon_config.cpp) calls them in order.
// Internal to platform/config.
#pragma once

#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "toml_reader.hpp"

namespace qfusion::config::detail {

// [engine] and its sub-tables (engine_section.cpp).
void read_engine(Reader& r, core::EngineConfig& e);
// [can] (can_section.cpp).
void read_can(Reader& r, CanSettings& c, std::vector<std::string>& errors);
// [gpio] (gpio_section.cpp).
void read_gpio(Reader& r, GpioSettings& g, std::vector<std::string>& errors);
// [loop], [realtime], [paths], [recording], [output] (runtime_sections.cpp).
void read_runtime(Reader& top, DaemonConfig& c);
// [sim], checked against the engine read before it (sim_section.cpp).
void read_sim(Reader& top, DaemonConfig& c, std::vector<std::string>& errors);

}  // namespace qfusion::config::detail
