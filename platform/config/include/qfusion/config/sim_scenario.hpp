// The simulated backend's scenario from a DaemonConfig: the sensors are the
// ones the engine is configured for (atom and quantum-noise config, classical
// rate, white noise, range, Gauss-Markov bias), the run from [sim].
#pragma once

#include <string>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::config {

// False (with the scenario field and rule in `error`) if sim::validate refuses
// it, or for a sled or vibration truth (sim.truth), which ScenarioConfig
// cannot hold: qfusion-sim builds those itself (sim/app/scenario_file.cpp).
bool scenario_config(const DaemonConfig& c, sim::ScenarioConfig& out, std::string& error);

}  // namespace qfusion::config
