// Text report of a qfusion-sim run.
#pragma once

#include <cstdio>
#include <string>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim::app {

void print_header(std::FILE* out, const ScenarioConfig& sc, const core::EngineConfig& ec);
void print_errors(std::FILE* out, const RunResult& r, double rate_hz);
void print_fringes(std::FILE* out, const RunResult& r);

}  // namespace qfusion::sim::app
