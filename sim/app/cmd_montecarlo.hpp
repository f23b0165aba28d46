// `qfusion-sim montecarlo`: Monte Carlo studies (cmd_montecarlo.cpp,
// docs/montecarlo-schema.md). Registers the subcommand on `app`; `run` runs
// it when it was parsed (exit code: 0 ok, 1 run-time failure, 2 bad arguments).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace qfusion::sim::app {

struct MontecarloCommand {
  CLI::App* cmd = nullptr;
  std::function<int()> run;
};

MontecarloCommand add_montecarlo_command(CLI::App& app);

}  // namespace qfusion::sim::app
