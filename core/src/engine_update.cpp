// The shot steps after the channels are combined (engine.cpp's
// process_shot): the suspect-prior rule, the filter update and the run of
// refusals that feeds fringe re-acquisition (fringe_reacquisition.hpp).
#include "qfusion/core/engine.hpp"

namespace qfusion::core {

using hal::ShotDecision;

bool Engine::refuse_suspect_fit(Resolution& res, std::uint8_t& used_mask) {
  if (res.decision != ShotDecision::Accepted || !reacq_.refuse_fit()) return false;
  res.decision = ShotDecision::RejectedResidual;
  used_mask = 0;
  ++counters_.shots_suspect_prior;
  return true;
}

double Engine::update_filter(const PendingShot& p, const Prior& prior, Resolution& res, std::uint8_t& used_mask) {
  if (res.decision != ShotDecision::Accepted) return 0.0;
  // z = a_c - a_q observes b + s a (error-state measurement).
  const double z = prior.a_c_raw - res.a_q;
  const double r = res.var_q + prior.var_c;
  const double gate = cfg_.mode == Mode::QFusion ? cfg_.filter.innovation_gate_sigma : 0.0;
  const BiasFilter::Update u = filter_.update(z, res.a_q, r, gate);
  if (u.applied) {
    have_accepted_shot_ = true;
    last_accepted_t_ = p.trigger.t;
    last_fringe_ = res.n;
  } else {
    res.decision = ShotDecision::RejectedInnovation;
    used_mask = 0;
  }
  return u.innovation;
}

void Engine::track_refusals(const PendingShot& p, const Prior& prior, const Resolution& res) {
  if (res.decision == ShotDecision::Accepted) {
    reacq_.on_accepted();
    return;
  }
  if (!reacq_.enabled() || !prior.ok) return;
  if (res.decision != ShotDecision::RejectedResidual && res.decision != ShotDecision::RejectedInnovation) return;
  reacq_.on_refusal();
  // The channel nearest the linear part of its fringe stands for the shot.
  double signals[kMaxChannels] = {};
  for (int c = 0; c < cfg_.atom.channels; ++c) signals[c] = p.readouts[c].signal;
  const int ch = channel_nearest_linear_part(models_, signals, cfg_.atom.channels, p.readout_mask);
  if (ch < 0) return;
  const RefusedShot r{prior.a_c_raw, prior.var_c, p.readouts[ch].signal, p.readouts[ch].atoms, ch};
  double bias = 0.0;
  if (reacq_.add(r, filter_.bias(), filter_.scale_factor(), resolvers_, bias)) reacquire(bias - filter_.bias());
}

}  // namespace qfusion::core
