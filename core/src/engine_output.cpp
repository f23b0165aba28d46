// The engine's outputs: the corrected classical sample (paper eq 3.5 with
// the scale factor) with its sigma and the navigation, and one status per shot.
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"

namespace qfusion::core {

// First-order blend of the output bias towards the filter's: b_out moves by
// (1 - e^{-dt/tau}) of the gap at every sample. It starts at (and jumps to)
// the filter's bias until a shot is accepted, while the filter has not
// converged (its bias sigma above filter.converged_sigma: a start-up would
// carry the initial bias error for tau) and after every fringe
// re-acquisition: those corrections are information, not shot noise.
inline double Engine::output_bias(hal::TimeNs t) {
  const bool converged = out_bias_var_ < cfg_.filter.converged_sigma * cfg_.filter.converged_sigma;
  if (!blend_started_ || !have_accepted_shot_ || !converged ||
      counters_.fringe_reacquisitions != blend_reacq_seen_) {
    blend_started_ = have_accepted_shot_;
    blend_reacq_seen_ = counters_.fringe_reacquisitions;
    blend_bias_ = out_bias_;
    blend_t_ = t;
    return blend_bias_;
  }
  const hal::TimeNs dt = t - blend_t_;
  if (dt != blend_dt_ns_) {
    // Jittered stamps change dt at every sample: below x = 1e-4 (5 ms
    // against T > 50 s) the series to x^4 is exact to rounding (the next
    // term is x^5 / 120 < 1e-18 x) and costs no exp.
    blend_dt_ns_ = dt;
    const double x = static_cast<double>(dt) * 1e-9 / cfg_.filter.output_bias_tau_s;
    blend_alpha_ = x < 1e-4 ? x * (1.0 - 0.5 * x * (1.0 - x / 3.0 * (1.0 - 0.25 * x))) : 1.0 - dm::exp(-x);
  }
  blend_bias_ += (out_bias_ - blend_bias_) * blend_alpha_;
  blend_t_ = t;
  return blend_bias_;
}

void Engine::publish_fused(const hal::ClassicalSample& s, double accel, std::uint16_t flags) {
  hal::FusedOutput out;
  out.t = s.t;
  out.seq = s.seq;
  // Eq 3.5, a = a_c - b, divided by the scale factor's gain 1 + s.
  const double a_filter = (accel - out_bias_) * out_inv_gain_;
  // var(b) grows from the last update at the Gauss-Markov rate.
  double bias_var = out_bias_var_;
  if (filter_started_ && s.t > filter_t_) {
    bias_var += out_bias_var_rate_ * static_cast<double>(s.t - filter_t_) * 1e-9;
  }
  const double nav_bias_var = bias_var;  // the navigation integrates the filter's bias
  // Qfusion mode only: the paper's eq 3.5 applies b as it is.
  if (cfg_.mode == Mode::QFusion && cfg_.filter.output_bias_tau_s > 0.0) {
    const double b = output_bias(s.t);
    out.accel = (accel - b) * out_inv_gain_;
    // The blend's lag d = b_filter - b_out is known; the filter's error is
    // orthogonal to everything it has seen, d included, so the output
    // bias's mean square error is var(b) + d^2.
    const double d = out_bias_ - b;
    bias_var += d * d;
    out.bias = b;
  } else {
    out.accel = a_filter;
    out.bias = out_bias_;
  }
  out.accel_sigma = dm::sqrt((bias_var + classical_var_) * out_inv_gain_ * out_inv_gain_);
  out.scale_factor = out_scale_;
  // The navigation integrates the filter's bias: a step in b is a kink in
  // velocity, not noise there, and a lagged bias would integrate into it.
  const bool nav_was_started = nav_.started();
  const hal::TimeNs nav_t0 = nav_.last_t();
  nav_.step(s.t, a_filter);
  if (nav_was_started) {
    const double g2 = out_inv_gain_ * out_inv_gain_;
    nav_sigma_.step(static_cast<double>(s.t - nav_t0) * 1e-9, dm::sqrt(nav_bias_var * g2), classical_var_ * g2);
  }
  if (nav_reset_pending_) {
    nav_.reset_position();
    nav_sigma_.reset_position();
    nav_reset_pending_ = false;
    ++nav_resets_;
  }
  out.velocity = nav_.velocity();
  out.position = nav_.position();
  out.fringe = last_fringe_;
  if (bias_var < cfg_.filter.converged_sigma * cfg_.filter.converged_sigma) {
    flags |= hal::fused_flags::kBiasConverged;
  }
  if (!have_accepted_shot_ || s.t - last_accepted_t_ > aiding_timeout_ns_) {
    flags |= hal::fused_flags::kNoQuantumAiding;
  }
  if (cfg_.filter.estimate_scale_factor) flags |= hal::fused_flags::kScaleFactorEstimated;
  if (reacq_.reacquiring()) flags |= hal::fused_flags::kReacquiring;
  out.flags = flags;
  sink_.on_fused(out);
}

void Engine::publish_shot(const PendingShot& p, const Prior& prior, const Resolution& res,
                          std::uint8_t used_mask, double innovation) {
  hal::ShotStatus st;
  st.t_trigger = p.trigger.t;
  st.seq = p.trigger.seq;
  st.decision = res.decision;
  st.channel_mask = used_mask;
  st.branch = res.branch;
  st.fringe = res.n;
  st.a_prior = prior.a_prior;
  st.a_prior_sigma = dm::sqrt(prior.var_prior);
  st.a_quantum = res.a_q;
  st.a_quantum_sigma = dm::sqrt(res.var_q);
  st.p_wrong = res.p_wrong;
  st.margin = res.margin;
  st.innovation = innovation;
  st.bias = filter_.bias();
  st.bias_sigma = dm::sqrt(filter_.bias_variance());
  st.scale_factor = filter_.scale_factor();
  sink_.on_shot(st);
}

// The filter summary the per-sample output uses until the next shot.
void Engine::refresh_output_sigma() {
  out_bias_ = filter_.bias();
  out_scale_ = filter_.scale_factor();
  out_inv_gain_ = 1.0 / (1.0 + out_scale_);
  out_bias_var_ = filter_.bias_variance();
  out_bias_var_rate_ = filter_.bias_variance_rate();
}

}  // namespace qfusion::core
