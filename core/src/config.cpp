#include "qfusion/core/config.hpp"

namespace qfusion::core {
namespace {

// Each check is written so that NaN fails it.
struct Checker {
  ConfigError err{};
  void in_open_closed(double v, double lo, double hi, const char* field, const char* rule) {
    if (err.ok && !(v > lo && v <= hi)) err = {false, field, rule, v};
  }
  void in_closed(double v, double lo, double hi, const char* field, const char* rule) {
    if (err.ok && !(v >= lo && v <= hi)) err = {false, field, rule, v};
  }
  void in_open(double v, double lo, double hi, const char* field, const char* rule) {
    if (err.ok && !(v > lo && v < hi)) err = {false, field, rule, v};
  }
  void require(bool cond, double v, const char* field, const char* rule) {
    if (err.ok && !cond) err = {false, field, rule, v};
  }
};

}  // namespace

EngineConfig paper_config() {
  EngineConfig c;
  c.mode = Mode::Paper;
  c.dual = DualCombine::Switch;
  c.quantum.model = QuantumNoise::Acceleration;
  c.filter.estimate_scale_factor = false;  // the paper's filter has no scale-factor state
  c.fringe.estimate = false;               // nor a fringe estimate: C and O are given
  c.filter.output_bias_tau_s = 0.0;        // eq 3.5 applies b as it is (the engine ignores it in paper mode)
  return c;
}

ConfigError validate(const EngineConfig& c) {
  Checker k;
  k.require(c.mode == Mode::Paper || c.mode == Mode::QFusion, static_cast<double>(c.mode), "mode",
            "paper or qfusion");
  k.require(c.dual == DualCombine::Switch || c.dual == DualCombine::Weighted,
            static_cast<double>(c.dual), "dual", "switch or weighted");
  k.require(c.quantum.model == QuantumNoise::Acceleration || c.quantum.model == QuantumNoise::Projection ||
                c.quantum.model == QuantumNoise::Detection,
            static_cast<double>(c.quantum.model), "quantum.model", "accel, projection or detection");
  k.require(c.quantum.sigma_choice == SigmaChoice::Formula || c.quantum.sigma_choice == SigmaChoice::Paper,
            static_cast<double>(c.quantum.sigma_choice), "quantum.sigma_choice", "formula or paper");
  const auto& a = c.atom;
  k.in_closed(a.wavelength_m, 1e-7, 1e-5, "atom.wavelength_m", "1e-7 .. 1e-5 m");
  k.in_open_closed(a.half_interrogation_s, 0.0, 10.0, "atom.half_interrogation_s", "> 0 and <= 10 s");
  k.require(a.channels == 1 || a.channels == 2, a.channels, "atom.channels", "1 or 2");
  k.in_closed(a.phi0_rad[0], -7.0, 7.0, "atom.phi0_rad[0]", "-7 .. 7 rad");
  k.in_closed(a.phi0_rad[1], -7.0, 7.0, "atom.phi0_rad[1]", "-7 .. 7 rad");
  k.in_open_closed(a.contrast, 0.0, 1.0, "atom.contrast", "> 0 and <= 1");
  k.in_open(a.offset, -1.0, 1.0, "atom.offset", "-1 < offset < 1");
  k.require(a.offset + a.contrast <= 1.0 + 1e-12 && a.offset - a.contrast >= -1.0 - 1e-12,
            a.offset, "atom.offset", "|offset| + contrast <= 1");
  k.in_closed(a.atoms_nominal, 1.0, 1e12, "atom.atoms_nominal", "1 .. 1e12");

  const auto& q = c.quantum;
  k.in_open_closed(q.paper_sigma, 0.0, 1.0, "quantum.paper_sigma", "> 0 and <= 1 m/s^2");
  k.in_closed(q.detection_sigma, 0.0, 1.0, "quantum.detection_sigma", "0 .. 1");
  k.require(q.model != QuantumNoise::Detection || q.detection_sigma > 0.0, q.detection_sigma,
            "quantum.detection_sigma", "> 0 with the detection noise model");

  const auto& cl = c.classical;
  k.in_open_closed(cl.rate_hz, 0.0, 1e6, "classical.rate_hz", "> 0 and <= 1e6 Hz");
  k.in_closed(cl.white_sigma, 0.0, 10.0, "classical.white_sigma", "0 .. 10 m/s^2");
  k.in_open_closed(cl.range, 0.0, 1e6, "classical.range", "> 0 and <= 1e6 m/s^2");
  k.in_open_closed(cl.max_gap_s, 0.0, 10.0, "classical.max_gap_s", "> 0 and <= 10 s");
  k.require(cl.max_gap_s * cl.rate_hz > 1.0, cl.max_gap_s, "classical.max_gap_s",
            "longer than one sample period (1 / classical.rate_hz)");
  k.in_closed(cl.prediction_sigma, 0.0, 1.0, "classical.prediction_sigma", "0 .. 1 m/s^2");
  k.in_closed(cl.timestamp_sigma_s, 0.0, 1.0, "classical.timestamp_sigma_s", "0 .. 1 s");
  k.in_closed(cl.group_delay_s, 0.0, 0.1, "classical.group_delay_s", "0 .. 0.1 s");
  k.in_closed(cl.smoother_span_s, 0.005, 0.5, "classical.smoother_span_s", "0.005 .. 0.5 s");
  k.require(cl.smoother_span_s * cl.rate_hz >= 2.0 && cl.smoother_span_s * cl.rate_hz <= 512.0, cl.smoother_span_s,
            "classical.smoother_span_s", "2 .. 512 sample periods (1 / classical.rate_hz)");
  k.in_closed(cl.dynamics_q, 0.0, 1e12, "classical.dynamics_q", "0 (learnt) .. 1e12 (m/s^3)^2/s");
  k.in_closed(cl.max_jump, 0.0, 1e6, "classical.max_jump", "0 (off) .. 1e6 m/s^2");
  k.require(cl.stuck_samples >= 0 && cl.stuck_samples <= 1000000, cl.stuck_samples, "classical.stuck_samples",
            "0 (off) .. 1e6");

  const auto& f = c.filter;
  k.in_open_closed(f.const_bias_sigma0, 0.0, 100.0, "filter.const_bias_sigma0", "> 0 and <= 100 m/s^2");
  k.in_closed(f.gm_sigma, 0.0, 100.0, "filter.gm_sigma", "0 .. 100 m/s^2");
  k.in_open_closed(f.gm_tau_s, 0.0, 1e9, "filter.gm_tau_s", "> 0 and <= 1e9 s");
  k.in_open_closed(f.scale_factor_sigma0, 0.0, 1.0, "filter.scale_factor_sigma0", "> 0 and <= 1");
  k.in_closed(f.innovation_gate_sigma, 0.0, 100.0, "filter.innovation_gate_sigma", "0 (off) .. 100");
  k.in_open_closed(f.converged_sigma, 0.0, 100.0, "filter.converged_sigma", "> 0 and <= 100 m/s^2");
  k.in_closed(f.output_bias_tau_s, 0.0, 1e6, "filter.output_bias_tau_s", "0 (off) .. 1e6 s");

  const auto& r = c.resolver;
  k.in_open(r.max_p_wrong, 0.0, 0.5, "resolver.max_p_wrong", "0 < p < 0.5");
  k.in_open_closed(r.residual_sigma, 0.0, 100.0, "resolver.residual_sigma", "> 0 and <= 100");
  k.in_closed(r.min_slope, 0.0, 0.99, "resolver.min_slope", "0 .. 0.99");
  k.require(r.paper_search_halfwidth >= 1 && r.paper_search_halfwidth <= 4,
            r.paper_search_halfwidth, "resolver.paper_search_halfwidth", "1 .. 4");
  k.require(r.reacquire_after == 0 || (r.reacquire_after >= 3 && r.reacquire_after <= 32), r.reacquire_after,
            "resolver.reacquire_after", "0 (off) or 3 .. 32");
  k.in_open_closed(r.reacquire_range, 0.0, 100.0, "resolver.reacquire_range", "> 0 and <= 100 m/s^2");

  const auto& fr = c.fringe;
  k.in_open_closed(fr.offset_sigma0, 0.0, 1.0, "fringe.offset_sigma0", "> 0 and <= 1");
  k.in_open_closed(fr.contrast_sigma0, 0.0, 1.0, "fringe.contrast_sigma0", "> 0 and <= 1");
  k.in_closed(fr.rate_sigma0, 0.0, 1.0, "fringe.rate_sigma0", "0 .. 1 per s");
  k.in_closed(fr.drift_sigma, 0.0, 1.0, "fringe.drift_sigma", "0 .. 1 per sqrt(s)");
  k.in_closed(fr.rate_drift_sigma, 0.0, 1.0, "fringe.rate_drift_sigma", "0 .. 1 per s^1.5");
  k.in_open_closed(fr.max_phase_sigma, 0.0, 3.0, "fringe.max_phase_sigma", "> 0 and <= 3 rad");

  const auto& t = c.timing;
  k.in_open_closed(t.readout_timeout_s, 0.0, 60.0, "timing.readout_timeout_s", "> 0 and <= 60 s");
  k.in_closed(t.min_trigger_period_s, 0.0, 60.0, "timing.min_trigger_period_s", "0 .. 60 s");
  k.in_open_closed(t.max_readout_latency_s, 0.0, 60.0, "timing.max_readout_latency_s", "> 0 and <= 60 s");
  k.require(t.max_readout_latency_s > 2.0 * a.half_interrogation_s, t.max_readout_latency_s,
            "timing.max_readout_latency_s", "longer than the shot (2 * atom.half_interrogation_s)");
  k.in_closed(t.trigger_sigma_s, 0.0, 1.0, "timing.trigger_sigma_s", "0 .. 1 s");
  k.in_open_closed(t.aiding_timeout_s, 0.0, 1e6, "timing.aiding_timeout_s", "> 0 and <= 1e6 s");
  return k.err;
}

}  // namespace qfusion::core
