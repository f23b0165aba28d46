// `qfusion-sim faults`: the fault campaign (cmd_faults.cpp, docs/faults.md).
#pragma once

#include <CLI/CLI.hpp>

#include "cmd_results.hpp"

namespace qfusion::sim::app {

Subcommand add_faults_command(CLI::App& app);

}  // namespace qfusion::sim::app
