// Sensor parameters in datasheet units: the alternative keys of a model
// parameter (the unit in the key's name), one of them at most, converted at
// load (datasheet_units.hpp) and logged for the scenario's echo.
#include <cmath>

#include "qfusion/config/datasheet_units.hpp"
#include "sections.hpp"

namespace qfusion::config::detail {

bool read_alternatives(Reader& r, const char* model_key, const char* what, std::initializer_list<TermKey> alts,
                       double& model, std::vector<DatasheetValue>& log, bool signed_value) {
  std::vector<std::string> given;
  if (r.has(model_key)) given.push_back(model_key);
  for (const TermKey& t : alts) {
    if (r.has(t.key)) given.push_back(t.key);
  }
  if (given.size() > 1) {
    std::string keys;
    for (std::size_t i = 0; i < given.size(); ++i) {
      keys += (i == 0 ? "" : i + 1 == given.size() ? " and " : ", ") + r.key(given[i]);
    }
    for (const TermKey& t : alts) r.get(t.key);  // reported here, not as unknown
    r.error(given[0], "conflicts: " + keys + " all set " + what + ": give one of them");
    return false;
  }
  for (const TermKey& t : alts) {
    double v = std::nan("");  // stays NaN when number() refuses the value
    const bool was = r.has(t.key);
    const std::string rule = std::string(signed_value ? "a finite number" : "> 0") + " " + t.unit;
    r.number(t.key, v, signed_value ? -1e300 : 0.0, 1e300, rule.c_str(), !signed_value);
    if (!was) continue;
    if (!std::isfinite(v)) return false;  // reported by number()
    model = t.to_model(v);
    log.push_back(DatasheetValue{r.key(model_key), r.key(t.key), v, t.unit});
    return true;
  }
  return false;
}

void refuse_unitless(Reader& r, const char* stem, const char* with_units) {
  if (!r.has(stem)) return;
  r.get(stem);
  r.error(stem, std::string("has no unit in its name: write it as ") + with_units);
}

}  // namespace qfusion::config::detail

namespace qfusion::config::detail {

void read_classical_noise(Reader& r, double rate_hz, double& white_sigma, std::vector<DatasheetValue>& log) {
  read_alternatives(
      r, "white_sigma", "the white noise",
      {{"noise_density_ug_per_rthz", "ug/sqrt(Hz)",
        [rate_hz](double v) { return units::white_sigma_from_density(units::ug_to_m_s2(v), rate_hz); }},
       {"noise_density_m_s2_per_rthz", "m/s^2/sqrt(Hz)",
        [rate_hz](double v) { return units::white_sigma_from_density(v, rate_hz); }},
       {"velocity_random_walk_m_s_per_rth", "m/s/sqrt(h)",
        [rate_hz](double v) { return units::white_sigma_from_vrw(v, rate_hz); }}},
      white_sigma, log);
  refuse_unitless(r, "noise_density", "noise_density_ug_per_rthz or noise_density_m_s2_per_rthz");
  refuse_unitless(r, "velocity_random_walk", "velocity_random_walk_m_s_per_rth");
}

void read_gm_bias(Reader& r, double& gm_sigma, double& gm_tau_s, std::vector<DatasheetValue>& log) {
  const bool bi = r.has("bias_instability_ug");
  const bool bi_tau = r.has("bias_instability_tau_s");
  read_alternatives(r, "gm_sigma", "the Gauss-Markov bias sigma",
                    {{"gm_sigma_ug", "ug", [](double v) { return units::ug_to_m_s2(v); }},
                     {"bias_instability_ug", "ug",
                      [](double v) { return units::gm_sigma_from_bias_instability(units::ug_to_m_s2(v)); }}},
                    gm_sigma, log);
  read_alternatives(r, "gm_tau_s", "the Gauss-Markov correlation time",
                    {{"bias_instability_tau_s", "s", [](double v) { return v; }}}, gm_tau_s, log);
  if (bi != bi_tau) {
    r.error(bi ? "bias_instability_ug" : "bias_instability_tau_s",
            "bias_instability_ug and bias_instability_tau_s go together (the Allan floor and its correlation time)");
  }
  refuse_unitless(r, "bias_instability", "bias_instability_ug (with bias_instability_tau_s)");
}

}  // namespace qfusion::config::detail
