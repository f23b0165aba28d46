// [sim]: the simulated backend's run, and its relations to [engine].
#include <cstdint>

#include <cmath>

#include "qfusion/config/datasheet_units.hpp"
#include "sections.hpp"

namespace qfusion::config::detail {

namespace {

// The truth profile and the true sensor's errors (datasheet units accepted);
// the atom sensitivity per sqrt(Hz) of [engine.quantum] to per shot.
void read_sim_sensor(Reader& r, DaemonConfig& c, std::vector<std::string>& errors) {
  using Truth = SimSettings::Truth;
  const int t = r.choice("truth", {"gm", "sled", "vibration", "static"},
                         "\"gm\" (band-limited Gauss-Markov), \"sled\", \"vibration\" or \"static\" (a = 0)");
  if (t >= 0) c.sim.truth = static_cast<Truth>(t);
  if (c.sim.truth == Truth::Static && r.has("truth_sigma_a")) {
    r.error("truth_sigma_a", "conflicts with truth = \"static\" (no motion: sigma_a = 0)");
  }
  std::vector<DatasheetValue>& log = c.datasheet;
  r.number("white_sigma", c.sim.white_sigma, 0.0, core::kClassicalFullScale, "> 0 m/s^2 per sample", true);
  read_classical_noise(r, c.engine.classical.rate_hz, c.sim.white_sigma, log);
  r.number("gm_sigma", c.sim.gm_sigma, 0.0, core::kClassicalFullScale, ">= 0 m/s^2");
  r.number("gm_tau_s", c.sim.gm_tau_s, 0.0, 1e12, "> 0 s", true);
  read_gm_bias(r, c.sim.gm_sigma, c.sim.gm_tau_s, log);
  read_alternatives(r, "const_bias", "the constant bias",
                    {{"const_bias_ug", "ug", [](double v) { return units::ug_to_m_s2(v); }}}, c.sim.const_bias, log,
                    true);
  read_alternatives(r, "scale_factor", "the scale-factor error",
                    {{"scale_factor_ppm", "ppm", [](double v) { return units::ppm_to_fraction(v); }}},
                    c.sim.scale_factor, log, true);
  if (std::abs(c.sim.const_bias) > core::kClassicalFullScale) {
    errors.push_back("sim.const_bias_ug: the constant bias must be within +-2000 m/s^2");
  }
  if (std::abs(c.sim.scale_factor) > 0.5) errors.push_back("sim.scale_factor_ppm: must be within +-5e5 ppm");
  for (const DatasheetValue& d : log) {
    if (d.model_key == "engine.quantum.paper_sigma" && d.unit.find("sqrt(Hz)") != std::string::npos) {
      c.engine.quantum.paper_sigma = units::shot_sigma_from_sensitivity(c.engine.quantum.paper_sigma,
                                                                        c.sim.shot_period_s);
    }
  }
}

}  // namespace

void read_sim(Reader& top, DaemonConfig& c, std::vector<std::string>& errors) {
  {
    Reader r = top.sub("sim");
    std::int64_t v = static_cast<std::int64_t>(c.sim.seed);
    r.integer("seed", v, 0, INT64_MAX, "an integer >= 0");
    c.sim.seed = static_cast<std::uint64_t>(v);
    v = static_cast<std::int64_t>(c.sim.run_index);
    r.integer("run_index", v, 0, INT64_MAX, "an integer >= 0");
    c.sim.run_index = static_cast<std::uint64_t>(v);
    r.number("duration_s", c.sim.duration_s, 1e-3, 1e8, "0.001 .. 1e8 s");
    r.number("pacing", c.sim.pacing, 0.0, 1000.0, "0 (as fast as possible) or a speed factor <= 1000 (1: real time)");
    r.number("shot_period_s", c.sim.shot_period_s, 1e-3, 1e6, "longer than 2 * engine.atom.half_interrogation_s, <= 1e6 s");
    r.number("trigger_offset_s", c.sim.trigger_offset_s, 0.0, 1e6, "0 .. shot_period_s - 2T s");
    r.number("readout_latency_s", c.sim.readout_latency_s, 0.0, 10.0, "0 .. 10 s");
    r.number("truth_sigma_a", c.sim.truth_sigma_a, 0.0, 1e4, "0 .. 1e4 m/s^2");
    r.number("truth_corner_hz", c.sim.truth_corner_hz, 0.0, 1e4, "> 0 and <= engine.classical.rate_hz / 20 Hz", true);
    r.number("const_bias", c.sim.const_bias, -core::kClassicalFullScale, core::kClassicalFullScale,
             "-2000 .. 2000 m/s^2");
    r.number("scale_factor", c.sim.scale_factor, -0.5, 0.5, "-0.5 .. 0.5");
    read_sim_sensor(r, c, errors);
    r.finish();
    const double two_T = 2.0 * c.engine.atom.half_interrogation_s;
    if (!core::validate(c.engine).ok) {
      // engine.* is reported below; relations to it would only repeat that.
    } else if (c.sim.shot_period_s <= two_T) {
      errors.push_back("sim.shot_period_s = " + fmt_num(c.sim.shot_period_s) +
                       ": must be longer than 2 * engine.atom.half_interrogation_s");
    } else if (c.sim.trigger_offset_s > c.sim.shot_period_s - two_T) {
      errors.push_back("sim.trigger_offset_s = " + fmt_num(c.sim.trigger_offset_s) +
                       ": must be <= sim.shot_period_s - 2 * engine.atom.half_interrogation_s");
    }
    if (core::validate(c.engine).ok && c.sim.truth_corner_hz > 0.05 * c.engine.classical.rate_hz) {
      errors.push_back("sim.truth_corner_hz = " + fmt_num(c.sim.truth_corner_hz) +
                       ": must be <= engine.classical.rate_hz / 20");
    }
  }
}

}  // namespace qfusion::config::detail
