// Scenario files: the daemon's parser, the flags on top, one Monte Carlo case.
#include "scenario_file.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "enum_options.hpp"
#include "qfusion/config/datasheet_units.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/fringe_resolver.hpp"

namespace qfusion::sim::app {

namespace {

void apply(const ScenarioOverrides& o, config::DaemonConfig& c) {
  if (o.mode) c.engine.mode = enum_of<core::Mode>(*o.mode);
  if (o.noise) c.engine.quantum.model = enum_of<core::QuantumNoise>(*o.noise);
  if (o.sigma) c.engine.quantum.sigma_choice = enum_of<core::SigmaChoice>(*o.sigma);
  if (o.dual) c.engine.dual = enum_of<core::DualCombine>(*o.dual);
  if (o.seed) c.sim.seed = *o.seed;
  if (o.run_index) c.sim.run_index = *o.run_index;
  if (o.duration_s) c.sim.duration_s = *o.duration_s;
  if (o.channels) c.engine.atom.channels = *o.channels;
  if (o.scale_factor_ppm) c.sim.scale_factor = config::units::ppm_to_fraction(*o.scale_factor_ppm);
  if (o.estimate_scale_factor) c.engine.filter.estimate_scale_factor = *o.estimate_scale_factor;
  if (o.output_bias_tau_s) c.engine.filter.output_bias_tau_s = *o.output_bias_tau_s;
  if (o.sigma_a) c.sim.truth_sigma_a = *o.sigma_a;
  if (o.corner_hz) c.sim.truth_corner_hz = *o.corner_hz;
  if (o.detection_sigma) c.engine.quantum.detection_sigma = *o.detection_sigma;
}

ProfileKind profile_of(config::SimSettings::Truth t) {
  switch (t) {
    case config::SimSettings::Truth::Sled: return ProfileKind::Sled;
    case config::SimSettings::Truth::Vibration: return ProfileKind::Vibration;
    default: return ProfileKind::GaussMarkov;  // static: the same with sigma_a = 0
  }
}

const char* truth_name(config::SimSettings::Truth t) {
  static const char* const names[] = {"gm", "sled", "vibration", "static"};
  return names[static_cast<int>(t)];
}

}  // namespace

bool load_scenario(const std::string& path, const ScenarioOverrides& o, ScenarioFile& out, std::string& error) {
  config::DaemonConfig c;
  const config::ConfigResult r = config::load_config_file(path, c);
  if (!r.ok) {
    error = r.message();
    if (!error.empty() && error.back() == '\n') error.pop_back();
    return false;
  }
  out.path = path;
  return scenario_from_config(c, o, out, error);
}

bool scenario_from_config(const config::DaemonConfig& parsed, const ScenarioOverrides& o, ScenarioFile& out,
                          std::string& error) {
  const std::string path = out.path;
  out = ScenarioFile{};
  out.path = path;
  out.config = parsed;
  config::DaemonConfig& c = out.config;
  apply(o, c);
  ScenarioConfig truth{};
  config::DaemonConfig base = c;  // the sled and vibration truths add to the gm one (make_scenario)
  if (base.sim.truth != config::SimSettings::Truth::Static) base.sim.truth = config::SimSettings::Truth::GaussMarkov;
  if (!config::scenario_config(base, truth, error)) return false;
  // The filter's model: the same sensors with the [engine] noise and bias
  // (the truth's [sim] values may differ from them).
  ScenarioConfig model = truth;
  model.classical.white_sigma = c.engine.classical.white_sigma;
  model.classical.gm_sigma = c.engine.filter.gm_sigma;
  model.classical.gm_tau_s = c.engine.filter.gm_tau_s;
  if (o.classical_rate_hz) {
    if (!(*o.classical_rate_hz >= kMinClassicalRateHz && *o.classical_rate_hz <= kMaxClassicalRateHz)) {
      error = "--classical-rate: must be in [100, 4000] Hz";
      return false;
    }
    set_classical_rate(truth.classical, *o.classical_rate_hz);
    set_classical_rate(model.classical, *o.classical_rate_hz);
  }
  const ScenarioError e = validate(truth);
  if (!e.ok) {
    error = std::string("invalid scenario: ") + e.field + " must be " + e.rule;
    return false;
  }
  CaseConfig& k = out.scenario_case;
  k.name = "scenario";
  k.label = path;
  k.scenario = truth;
  k.engine = engine_config(model, c.engine);
  k.profile = profile_of(c.sim.truth);
  const core::ConfigError ce = core::validate(k.engine);
  if (!ce.ok) {
    error = std::string("invalid engine configuration: ") + ce.field + " must be " + ce.rule;
    return false;
  }
  return true;
}

bool scenario_study(const std::string& path, const ScenarioOverrides& o, std::uint64_t runs, StudyConfig& st,
                    std::string& error) {
  ScenarioFile f;
  if (!load_scenario(path, o, f, error)) return false;
  st = StudyConfig{};
  st.name = "scenario";
  st.title = "scenario " + path;
  st.seed = f.scenario_case.scenario.seed;
  st.runs = runs != 0 ? runs : 200;
  st.duration_s = f.scenario_case.scenario.duration_s;
  st.cases = {f.scenario_case};
  return true;
}

namespace {

void row(std::FILE* out, const ScenarioFile& f, const char* key, double model, const char* unit,
         const std::string& equivalents = "") {
  std::string given = "-";
  for (const config::DatasheetValue& d : f.config.datasheet) {
    if (d.model_key == key) {
      char b[160];
      std::snprintf(b, sizeof b, "%s = %.6g %s", d.key.c_str(), d.value, d.unit.c_str());
      given = b;
    }
  }
  char m[96];
  std::snprintf(m, sizeof m, "%.6g %s", model, unit);
  std::fprintf(out, "%-34s %-58s %-28s %s\n", key, given.c_str(), m, equivalents.c_str());
}

std::string fmt(const char* format, double a, double b = 0.0) {
  char buf[128];
  std::snprintf(buf, sizeof buf, format, a, b);
  return buf;
}

}  // namespace

void print_scenario(std::FILE* out, const ScenarioFile& f) {
  namespace u = config::units;
  const ScenarioConfig& s = f.scenario_case.scenario;
  const core::EngineConfig& e = f.scenario_case.engine;
  const double rate = s.classical.rate_hz;
  auto noise_eq = [rate](double sigma) {
    return fmt("= %.6g ug/sqrt(Hz), ", u::m_s2_to_ug(u::density_from_white_sigma(sigma, rate))) +
           fmt("%.6g m/s/sqrt(h)", u::vrw_from_white_sigma(sigma, rate));
  };
  std::fprintf(out, "scenario %s (truth %s, mode %s, %g s, seed %llu)\n", f.path.c_str(),
               truth_name(f.config.sim.truth), core::to_string(e.mode), s.duration_s,
               static_cast<unsigned long long>(s.seed));
  std::fprintf(out, "%-34s %-58s %-28s %s\n", "parameter", "given as (datasheet)", "model", "in datasheet units");
  std::fprintf(out, "# atom sensor\n");
  row(out, f, "engine.atom.wavelength_m", e.atom.wavelength_m, "m");
  row(out, f, "engine.atom.half_interrogation_s", e.atom.half_interrogation_s, "s");
  row(out, f, "engine.atom.atoms_nominal", e.atom.atoms_nominal, "atoms");
  row(out, f, "engine.atom.contrast", e.atom.contrast, "");
  row(out, f, "engine.atom.channels", e.atom.channels, "");
  row(out, f, "sim.shot_period_s", s.atom.shot_period_s, "s", fmt("= %.6g Hz shot rate", 1.0 / s.atom.shot_period_s));
  std::fprintf(out, "%-34s %-58s %s\n", "engine.quantum.model", "-", core::to_string(e.quantum.model));
  std::fprintf(out, "%-34s %-58s %s\n", "engine.quantum.sigma_choice", "-", core::to_string(e.quantum.sigma_choice));
  row(out, f, "engine.quantum.paper_sigma", e.quantum.paper_sigma, "m/s^2 per shot",
      fmt("= %.6g ug/sqrt(Hz) (used with sigma_choice = paper)",
          u::m_s2_to_ug(e.quantum.paper_sigma * std::sqrt(s.atom.shot_period_s))));
  {
    // The accel model's sigma_q as used: the formula's or paper_sigma.
    const core::AtomModel m(e.atom.wavelength_m, e.atom.half_interrogation_s, e.atom.phi0_rad[0], e.atom.contrast,
                            e.atom.offset);
    const double sq = core::paper_sigma_q(m, e.quantum, e.atom.atoms_nominal);
    row(out, f, "sigma_q (accel model, as used)", sq, "m/s^2 per shot",
        fmt("= %.6g ug/sqrt(Hz) (1-s Allan deviation)", u::m_s2_to_ug(sq * std::sqrt(s.atom.shot_period_s))));
  }
  row(out, f, "engine.quantum.detection_sigma", e.quantum.detection_sigma, "(of S/N)");
  std::fprintf(out, "# classical sensor: the filter's model\n");
  row(out, f, "engine.classical.rate_hz", e.classical.rate_hz, "Hz");
  row(out, f, "engine.classical.white_sigma", e.classical.white_sigma, "m/s^2 per sample", noise_eq(e.classical.white_sigma));
  row(out, f, "engine.filter.gm_sigma", e.filter.gm_sigma, "m/s^2",
      fmt("= %.6g ug, Allan peak %.6g ug", u::m_s2_to_ug(e.filter.gm_sigma),
          u::m_s2_to_ug(e.filter.gm_sigma * u::kGmAllanPeak)));
  row(out, f, "engine.filter.gm_tau_s", e.filter.gm_tau_s, "s");
  std::fprintf(out, "# classical sensor: the truth\n");
  row(out, f, "sim.white_sigma", s.classical.white_sigma, "m/s^2 per sample", noise_eq(s.classical.white_sigma));
  row(out, f, "sim.gm_sigma", s.classical.gm_sigma, "m/s^2",
      fmt("= %.6g ug, Allan peak %.6g ug", u::m_s2_to_ug(s.classical.gm_sigma),
          u::m_s2_to_ug(s.classical.gm_sigma * u::kGmAllanPeak)));
  row(out, f, "sim.gm_tau_s", s.classical.gm_tau_s, "s");
  row(out, f, "sim.const_bias", s.classical.const_bias, "m/s^2", fmt("= %.6g ug", u::m_s2_to_ug(s.classical.const_bias)));
  row(out, f, "sim.scale_factor", s.classical.scale_factor, "", fmt("= %.6g ppm", s.classical.scale_factor * 1e6));
  std::fprintf(out, "# truth profile\n");
  row(out, f, "sim.truth_sigma_a", s.truth.sigma_a, "m/s^2");
  row(out, f, "sim.truth_corner_hz", s.truth.corner_hz, "Hz");
}

}  // namespace qfusion::sim::app
