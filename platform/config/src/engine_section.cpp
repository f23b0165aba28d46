// [engine]: the core::EngineConfig keys; core::validate checks the ranges.
#include "qfusion/config/datasheet_units.hpp"
#include "sections.hpp"

namespace qfusion::config::detail {

void read_engine(Reader& r, core::EngineConfig& e, std::vector<DatasheetValue>& log) {
  // preset first: the other keys override it.
  const int preset = r.choice("preset", {"qfusion", "paper"}, "\"qfusion\" (defaults) or \"paper\" (paper_config())");
  if (preset == 1) e = core::paper_config();
  if (const auto m = r.name<core::Mode>("mode")) e.mode = *m;
  if (const auto d = r.name<core::DualCombine>("dual")) e.dual = *d;

  // Ranges here only catch type errors and non-finite values; core::validate
  // gives the allowed ranges (reported under the same keys).
  constexpr double kInf = 1e300;
  {
    Reader a = r.sub("atom");
    a.number("wavelength_m", e.atom.wavelength_m, -kInf, kInf, "a finite number [m]");
    a.number("half_interrogation_s", e.atom.half_interrogation_s, -kInf, kInf, "a finite number [s]");
    a.integer("channels", e.atom.channels, 1, 2, "1 or 2");
    if (const toml::node* n = a.get("phi0_rad")) {
      const toml::array* arr = n->as_array();
      if (arr == nullptr || arr->size() < 1 || arr->size() > 2) {
        a.error("phi0_rad", std::string("must be an array of 1 or 2 numbers [rad], got ") + type_name(*n) + line_of(*n));
      } else {
        for (std::size_t i = 0; i < arr->size(); ++i) {
          const toml::node& x = *arr->get(i);
          double v = 0.0;
          if (auto iv = x.as_integer()) {
            v = static_cast<double>(iv->get());
          } else if (auto fv = x.as_floating_point()) {
            v = fv->get();
          } else {
            a.error("phi0_rad", "element " + std::to_string(i) + " must be a number [rad]");
            continue;
          }
          e.atom.phi0_rad[i] = v;
        }
      }
    }
    a.number("contrast", e.atom.contrast, -kInf, kInf, "a finite number");
    a.number("offset", e.atom.offset, -kInf, kInf, "a finite number");
    a.number("atoms_nominal", e.atom.atoms_nominal, -kInf, kInf, "a finite number");
    a.finish();
  }
  {
    Reader q = r.sub("quantum");
    if (const auto m = q.name<core::QuantumNoise>("model")) e.quantum.model = *m;
    if (const auto c = q.name<core::SigmaChoice>("sigma_choice")) e.quantum.sigma_choice = *c;
    q.number("paper_sigma", e.quantum.paper_sigma, -kInf, kInf, "a finite number [m/s^2]");
    q.number("detection_sigma", e.quantum.detection_sigma, -kInf, kInf, "a finite number");
    // The atom sensitivity sets paper_sigma (the accel model's sigma_q); per
    // sqrt(Hz) it is converted with sim.shot_period_s (read_sim).
    const bool choice_given = q.has("sigma_choice");
    if (read_alternatives(q, "paper_sigma", "the per-shot sigma of the accel model",
                          {{"sensitivity_m_s2_per_shot", "m/s^2 per shot", [](double v) { return v; }},
                           {"sensitivity_m_s2_per_rthz", "m/s^2/sqrt(Hz)", [](double v) { return v; }},
                           {"sensitivity_ug_per_rthz", "ug/sqrt(Hz)", [](double v) { return units::ug_to_m_s2(v); }}},
                          e.quantum.paper_sigma, log)) {
      if (e.quantum.model != core::QuantumNoise::Acceleration) {
        q.error("model", "the atom sensitivity keys are the \"accel\" model's sigma_q: set model = \"accel\"");
      } else if (choice_given && e.quantum.sigma_choice != core::SigmaChoice::Paper) {
        q.error("sigma_choice", "the atom sensitivity keys set sigma_q: sigma_choice must be \"paper\" or not given");
      }
      e.quantum.sigma_choice = core::SigmaChoice::Paper;
    }
    refuse_unitless(q, "sensitivity", "sensitivity_m_s2_per_shot, sensitivity_m_s2_per_rthz or sensitivity_ug_per_rthz");
    q.finish();
  }
  {
    Reader c = r.sub("classical");
    c.number("rate_hz", e.classical.rate_hz, -kInf, kInf, "a finite number [Hz]");
    c.number("white_sigma", e.classical.white_sigma, -kInf, kInf, "a finite number [m/s^2]");
    // The CAN frame carries +-2000 m/s^2: a wider engine range could never be used.
    static_assert(core::kClassicalFullScale == 2000.0, "the messages below name the full scale");
    c.number("range", e.classical.range, 0.0, core::kClassicalFullScale,
             "> 0 and <= 2000 m/s^2 (the classical CAN frame's range)", true);
    c.number("max_gap_s", e.classical.max_gap_s, -kInf, kInf, "a finite number [s]");
    c.number("prediction_sigma", e.classical.prediction_sigma, -kInf, kInf, "a finite number [m/s^2]");
    c.number("timestamp_sigma_s", e.classical.timestamp_sigma_s, -kInf, kInf, "a finite number [s]");
    c.number("group_delay_s", e.classical.group_delay_s, -kInf, kInf, "a finite number [s]");
    c.boolean("window_smoother", e.classical.window_smoother);
    c.number("smoother_span_s", e.classical.smoother_span_s, -kInf, kInf, "a finite number [s]");
    c.number("dynamics_q", e.classical.dynamics_q, -kInf, kInf, "a finite number [(m/s^3)^2/s]");
    c.number("max_jump", e.classical.max_jump, -kInf, kInf, "a finite number [m/s^2]");
    read_classical_noise(c, e.classical.rate_hz, e.classical.white_sigma, log);
    c.integer("stuck_samples", e.classical.stuck_samples, -1000000000, 1000000000, "an integer");
    c.finish();
  }
  {
    Reader f = r.sub("filter");
    f.number("const_bias_sigma0", e.filter.const_bias_sigma0, -kInf, kInf, "a finite number [m/s^2]");
    f.number("gm_sigma", e.filter.gm_sigma, -kInf, kInf, "a finite number [m/s^2]");
    f.number("gm_tau_s", e.filter.gm_tau_s, -kInf, kInf, "a finite number [s]");
    read_gm_bias(f, e.filter.gm_sigma, e.filter.gm_tau_s, log);
    f.boolean("estimate_scale_factor", e.filter.estimate_scale_factor);
    f.number("scale_factor_sigma0", e.filter.scale_factor_sigma0, -kInf, kInf, "a finite number");
    f.number("innovation_gate_sigma", e.filter.innovation_gate_sigma, -kInf, kInf, "a finite number");
    f.number("converged_sigma", e.filter.converged_sigma, -kInf, kInf, "a finite number [m/s^2]");
    f.number("output_bias_tau_s", e.filter.output_bias_tau_s, -kInf, kInf, "a finite number [s]");
    f.finish();
  }
  {
    Reader s = r.sub("resolver");
    s.number("max_p_wrong", e.resolver.max_p_wrong, -kInf, kInf, "a finite number");
    s.number("residual_sigma", e.resolver.residual_sigma, -kInf, kInf, "a finite number");
    s.number("min_slope", e.resolver.min_slope, -kInf, kInf, "a finite number");
    s.integer("paper_search_halfwidth", e.resolver.paper_search_halfwidth, -1000, 1000, "an integer");
    s.integer("reacquire_after", e.resolver.reacquire_after, -1000, 1000, "an integer");
    s.number("reacquire_range", e.resolver.reacquire_range, -kInf, kInf, "a finite number [m/s^2]");
    s.finish();
  }
  {
    Reader f = r.sub("fringe");
    f.boolean("estimate", e.fringe.estimate);
    f.number("offset_sigma0", e.fringe.offset_sigma0, -kInf, kInf, "a finite number");
    f.number("contrast_sigma0", e.fringe.contrast_sigma0, -kInf, kInf, "a finite number");
    f.number("rate_sigma0", e.fringe.rate_sigma0, -kInf, kInf, "a finite number [1/s]");
    f.number("drift_sigma", e.fringe.drift_sigma, -kInf, kInf, "a finite number [1/sqrt(s)]");
    f.number("rate_drift_sigma", e.fringe.rate_drift_sigma, -kInf, kInf, "a finite number [1/s^1.5]");
    f.number("max_phase_sigma", e.fringe.max_phase_sigma, -kInf, kInf, "a finite number [rad]");
    f.finish();
  }
  {
    Reader t = r.sub("timing");
    t.number("readout_timeout_s", e.timing.readout_timeout_s, -kInf, kInf, "a finite number [s]");
    t.number("min_trigger_period_s", e.timing.min_trigger_period_s, -kInf, kInf, "a finite number [s]");
    t.number("max_readout_latency_s", e.timing.max_readout_latency_s, -kInf, kInf, "a finite number [s]");
    t.number("aiding_timeout_s", e.timing.aiding_timeout_s, -kInf, kInf, "a finite number [s]");
    t.number("trigger_sigma_s", e.timing.trigger_sigma_s, -kInf, kInf, "a finite number [s]");
    t.finish();
  }
  r.finish();
}

}  // namespace qfusion::config::detail
