// The result-study subcommands of qfusion-sim: `draws` (the paper's Figs 3/4
// single-shot draw study, cmd_draws.cpp) and `allan` (the static Allan
// deviation study, cmd_allan.cpp). Each add_* registers its subcommand and
// options on `app` and returns it with the function that runs it when parsed.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace qfusion::sim::app {

struct Subcommand {
  CLI::App* cmd = nullptr;
  std::function<int()> run;  // exit code: 0 ok, 1 run-time failure, 2 bad arguments
};

Subcommand add_draws_command(CLI::App& app);
Subcommand add_allan_command(CLI::App& app);

}  // namespace qfusion::sim::app
