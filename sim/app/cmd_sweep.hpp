// `qfusion-sim sweep` (cmd_sweep.cpp) and `qfusion-sim merge` (cmd_merge.cpp):
// parameter sweeps, their shards and the merge of the shards
// (docs/simulation.md "Sweeps", docs/slurm.md).
#pragma once

#include <CLI/CLI.hpp>

#include "cmd_results.hpp"

namespace qfusion::sim::app {

Subcommand add_sweep_command(CLI::App& app);
Subcommand add_merge_command(CLI::App& app);

}  // namespace qfusion::sim::app
