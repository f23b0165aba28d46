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
  const BiasFilter::Update u = filter_.update(z, res.a_q, r, gate, filter_t_);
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
  if (reacq_.add(r, filter_.bias(), filter_.scale_factor(), resolvers_, bias)) reacquire(bias - filter_.bias(), filter_t_);
}

void Engine::track_fringe(const PendingShot& p, const Prior& prior, const Resolution& res, bool after_refusal) {
  // Only accepted shots that follow no refusal (residual, innovation), and
  // none while re-acquiring: a wrong prior (a bias step) would teach the
  // estimate a wrong phase, and the few shots a sudden loss of contrast lets
  // through would teach it a level that is gone when the fault ends. A
  // drifting fringe keeps its shots accepted (a fraction of the residual
  // gate per shot) and is followed.
  if (!prior.ok || res.decision != ShotDecision::Accepted || after_refusal || reacq_.reacquiring()) return;
  // Shots that all sit at one phase cannot separate the offset from the
  // bias (phase_diversity.hpp): the estimate is held.
  phase_diversity_.add(models_[0].phase(prior.a_prior));
  if (!phase_diversity_.diverse()) {
    ++counters_.fringe_held_static;
    return;
  }
  const double t_s = static_cast<double>(p.trigger.t) * 1e-9;
  for (int ch = 0; ch < cfg_.atom.channels; ++ch) {
    if (!(p.readout_mask & (1u << ch))) continue;
    const hal::ShotReadout& r = p.readouts[ch];
    const double scale = models_[ch].scale();
    const FringeUpdate u = fringe_[ch].update(t_s, r.signal, models_[ch].phase(prior.a_prior),
                                              scale * scale * prior.var_prior,
                                              resolvers_[ch].signal_variance(r.signal, r.atoms));
    if (u == FringeUpdate::Outlier) ++counters_.fringe_outliers;
    if (u == FringeUpdate::Applied) set_fringe(ch);
  }
}

void Engine::set_fringe(int ch) {
  const FringeTracker& f = fringe_[ch];
  models_[ch].set_fringe(f.offset(), f.contrast());
  resolvers_[ch].set_fringe(f.offset(), f.contrast(), f.var_offset(), f.var_contrast(), f.cov());
}

}  // namespace qfusion::core
