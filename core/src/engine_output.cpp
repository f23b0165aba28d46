// The engine's outputs: the corrected classical sample (paper eq 3.5 with
// the scale factor) with its sigma and the navigation, and one status per shot.
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"

namespace qfusion::core {

void Engine::publish_fused(const hal::ClassicalSample& s, double accel, std::uint16_t flags) {
  hal::FusedOutput out;
  out.t = s.t;
  out.seq = s.seq;
  // Eq 3.5, a = a_c - b, divided by the scale factor's gain 1 + s.
  out.accel = (accel - out_bias_) * out_inv_gain_;
  // var(b) grows from the last update at the Gauss-Markov rate.
  double bias_var = out_bias_var_;
  if (filter_started_ && s.t > filter_t_) {
    bias_var += out_bias_var_rate_ * static_cast<double>(s.t - filter_t_) * 1e-9;
  }
  out.accel_sigma = dm::sqrt((bias_var + classical_var_) * out_inv_gain_ * out_inv_gain_);
  out.bias = out_bias_;
  out.scale_factor = out_scale_;
  nav_.step(s.t, out.accel);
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
