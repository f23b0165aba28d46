// The configuration preamble of the qfusion programs: the TOML file named by
// --config, loaded and validated, or every problem reported the same way:
//   PROGRAM: invalid configuration:
//   key[ = value]: problem (allowed ...)      (one line each)
#pragma once

#include <string>

#include "qfusion/config/daemon_config.hpp"

namespace qfusion::app {

// An empty path (no --config given) keeps cfg's defaults. False after
// printing the errors on stderr: the caller exits 2 (bad configuration).
bool load_config_or_report(const char* program, const std::string& path, config::DaemonConfig& cfg);

}  // namespace qfusion::app
