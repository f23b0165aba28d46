// The engine's per-shot status output (the per-sample fused output is in
// engine_classical.cpp, with the rest of the classical path).
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"

namespace qfusion::core {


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
