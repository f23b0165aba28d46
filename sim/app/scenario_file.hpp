// Scenario files for qfusion-sim run / montecarlo --config: qfusiond's TOML
// ([engine] the sensors and the filter's model, [sim] the run, the truth
// profile and the true sensor errors), read by the daemon's own parser
// (config::load_config_file, config::scenario_config), with the command
// line's explicitly given flags applied on top (docs/scenarios.md).
#pragma once

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/sim/montecarlo.hpp"

namespace qfusion::sim::app {

// Flags given on the command line; each wins over its key in the file.
struct ScenarioOverrides {
  std::optional<std::string> mode, noise, sigma, dual;  // engine.mode, engine.quantum.*, engine.dual
  std::optional<std::uint64_t> seed, run_index;         // sim.seed, sim.run_index
  std::optional<double> duration_s;                     // sim.duration_s
  std::optional<int> channels;                          // engine.atom.channels
  std::optional<double> scale_factor_ppm;               // sim.scale_factor
  std::optional<bool> estimate_scale_factor;            // engine.filter.estimate_scale_factor
  std::optional<double> output_bias_tau_s;              // engine.filter.output_bias_tau_s
  std::optional<double> sigma_a, corner_hz;             // sim.truth_sigma_a, sim.truth_corner_hz
  std::optional<double> detection_sigma;                // engine.quantum.detection_sigma
  std::optional<double> classical_rate_hz;              // both sensors at this rate, same density
};

struct ScenarioFile {
  std::string path;
  config::DaemonConfig config;  // as read, with the overrides applied
  // The one case: scenario = the true sensors and the run, engine = the
  // filter's model (engine_config of the [engine] sensors), its profile.
  CaseConfig scenario_case;
};

// False with the parser's messages (one per line) or the scenario's refusal in `error`.
bool load_scenario(const std::string& path, const ScenarioOverrides& o, ScenarioFile& out, std::string& error);
// The same from a configuration already parsed (parse_config); out.path names it.
bool scenario_from_config(const config::DaemonConfig& c, const ScenarioOverrides& o, ScenarioFile& out,
                          std::string& error);

// The Monte Carlo study of a scenario file: one case named "scenario".
// runs 0: 200.
bool scenario_study(const std::string& path, const ScenarioOverrides& o, std::uint64_t runs, StudyConfig& st,
                    std::string& error);

// Every sensor parameter: its name, the datasheet value it was given in (if
// any) and the model value, then the run and the truth.
void print_scenario(std::FILE* out, const ScenarioFile& f);

}  // namespace qfusion::sim::app
