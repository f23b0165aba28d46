#include "qfusion/config/sim_scenario.hpp"

#include <sstream>

namespace qfusion::config {

bool scenario_config(const DaemonConfig& c, sim::ScenarioConfig& s, std::string& error) {
  s = sim::ScenarioConfig{};
  if (c.sim.truth == SimSettings::Truth::Sled || c.sim.truth == SimSettings::Truth::Vibration) {
    // sim::ScenarioConfig is the Gauss-Markov truth's (static: sigma_a = 0).
    error = std::string("sim.truth = \"") + (c.sim.truth == SimSettings::Truth::Sled ? "sled" : "vibration") +
            "\": this tool runs the \"gm\" or \"static\" truth (sled and vibration: qfusion-sim run / montecarlo "
            "--config)";
    return false;
  }
  s.seed = c.sim.seed;
  s.run_index = c.sim.run_index;
  s.duration_s = c.sim.duration_s;
  s.truth.sigma_a = c.sim.truth == SimSettings::Truth::Static ? 0.0 : c.sim.truth_sigma_a;
  s.truth.corner_hz = c.sim.truth_corner_hz;
  s.classical.rate_hz = c.engine.classical.rate_hz;
  // The true sensor: [sim]'s values where given, else what the filter assumes.
  s.classical.white_sigma = c.sim.white_sigma >= 0.0 ? c.sim.white_sigma : c.engine.classical.white_sigma;
  s.classical.range = c.engine.classical.range;
  s.classical.const_bias = c.sim.const_bias;
  s.classical.gm_sigma = c.sim.gm_sigma >= 0.0 ? c.sim.gm_sigma : c.engine.filter.gm_sigma;
  s.classical.gm_tau_s = c.sim.gm_tau_s >= 0.0 ? c.sim.gm_tau_s : c.engine.filter.gm_tau_s;
  s.classical.scale_factor = c.sim.scale_factor;
  s.atom.atom = c.engine.atom;
  s.atom.noise = c.engine.quantum;
  if (s.atom.noise.model != core::QuantumNoise::Detection && s.atom.noise.detection_sigma == 0.0) {
    s.atom.noise.detection_sigma = sim::AtomSensorConfig{}.noise.detection_sigma;  // unused by this model
  }
  s.atom.shot_period_s = c.sim.shot_period_s;
  s.atom.trigger_offset_s = c.sim.trigger_offset_s;
  s.atom.readout_latency_s = c.sim.readout_latency_s;
  const sim::ScenarioError e = sim::validate(s);
  if (!e.ok) {
    std::ostringstream o;
    o << "sim: scenario " << e.field << " = " << e.value << ": must be " << e.rule
      << " (set from [sim] and [engine])";
    error = o.str();
    return false;
  }
  return true;
}

}  // namespace qfusion::config
