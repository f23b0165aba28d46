// Text report of a qfusion-sim run.
#pragma once

#include <cstdio>
#include <string>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim::app {

const char* mode_name(core::Mode m);
const char* noise_name(core::QuantumNoise n);
const char* sigma_name(core::SigmaChoice s);
const char* dual_name(core::DualCombine d);

void print_header(std::FILE* out, const ScenarioConfig& sc, const core::EngineConfig& ec);
void print_errors(std::FILE* out, const RunResult& r, double rate_hz);
void print_fringes(std::FILE* out, const RunResult& r);

}  // namespace qfusion::sim::app
