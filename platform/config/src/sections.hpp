// The sections of the daemon's configuration, one reader each (the files
// named below); parse_config (daemon_config.cpp) calls them in order.
// Internal to platform/config.
#pragma once

#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "toml_reader.hpp"

namespace qfusion::config::detail {

// [engine] and its sub-tables (engine_section.cpp); datasheet-unit keys
// are logged in `log`.
void read_engine(Reader& r, core::EngineConfig& e, std::vector<DatasheetValue>& log);

// A datasheet-unit key of a model parameter (datasheet_terms.cpp).
struct TermKey {
  const char* key;   // "noise_density_ug_per_rthz"
  const char* unit;  // "ug/sqrt(Hz)"
  std::function<double(double)> to_model;
};
// At most one of model_key and alts may be in r's table (else an error
// naming them, `what` saying which parameter); a given alternative must be
// > 0 (any finite value with signed_value), sets `model` and is logged.
// True when an alternative was given and read.
bool read_alternatives(Reader& r, const char* model_key, const char* what, std::initializer_list<TermKey> alts,
                       double& model, std::vector<DatasheetValue>& log, bool signed_value = false);
// A key without its unit ("noise_density"): refused, naming the keys with units.
void refuse_unitless(Reader& r, const char* stem, const char* with_units);
// The classical noise and bias keys shared by [engine.*] and [sim]:
// white noise at rate_hz, Gauss-Markov sigma and tau (datasheet_terms.cpp).
void read_classical_noise(Reader& r, double rate_hz, double& white_sigma, std::vector<DatasheetValue>& log);
void read_gm_bias(Reader& r, double& gm_sigma, double& gm_tau_s, std::vector<DatasheetValue>& log);
// [can] (can_section.cpp).
void read_can(Reader& r, CanSettings& c, std::vector<std::string>& errors);
// [gpio] (gpio_section.cpp).
void read_gpio(Reader& r, GpioSettings& g, std::vector<std::string>& errors);
// [loop], [realtime], [paths], [recording], [output] (runtime_sections.cpp).
void read_runtime(Reader& top, DaemonConfig& c);
// [sim], checked against the engine read before it (sim_section.cpp).
void read_sim(Reader& top, DaemonConfig& c, std::vector<std::string>& errors);

}  // namespace qfusion::config::detail
