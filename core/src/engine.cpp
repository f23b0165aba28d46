// The engine as an orchestrator: each input runs through its steps, each
// step's algorithm lives in its own part (engine.hpp lists them). Output
// publishing is in engine_output.cpp, the per-sample path in
// engine_classical.cpp, checkpoints in engine_checkpoint.cpp.
#include "qfusion/core/engine.hpp"

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/limits.hpp"

namespace qfusion::core {
namespace {

using hal::ShotDecision;
using hal::TimeNs;

TimeNs to_ns(double seconds) { return static_cast<TimeNs>(dm::round_half_away(seconds * 1e9)); }
// The block of the dynamics estimate's differences (dynamics_estimate.hpp).
constexpr double kDynamicsLag_s = 0.1;

}  // namespace

Engine::Engine(const EngineConfig& cfg, hal::OutputSink& sink) : cfg_(cfg), sink_(sink) {
  configured_ = validate(cfg).ok;
  if (!configured_) return;
  const AtomConfig& a = cfg_.atom;
  for (int ch = 0; ch < a.channels; ++ch) {
    models_[ch] = AtomModel(a.wavelength_m, a.half_interrogation_s, a.phi0_rad[ch], a.contrast, a.offset);
    resolvers_[ch] = FringeResolver(models_[ch], cfg_.mode, cfg_.quantum, cfg_.resolver, a.atoms_nominal);
  }
  track_fringe_ = cfg_.mode == Mode::QFusion && cfg_.fringe.estimate;
  if (track_fringe_) {
    for (int ch = 0; ch < a.channels; ++ch) {
      fringe_[ch] = FringeTracker(a, cfg_.fringe);
      set_fringe(ch);
    }
  }
  filter_ = BiasFilter(cfg_.filter);
  checks_ = ClassicalChecks(cfg_.classical);
  reacq_ = FringeReacquisition(cfg_.mode, cfg_.resolver);
  two_T_ns_ = to_ns(2.0 * a.half_interrogation_s);
  max_gap_ns_ = to_ns(cfg_.classical.max_gap_s);
  shots_ = ShotMatcher(a.channels, two_T_ns_, to_ns(cfg_.timing.max_readout_latency_s),
                       to_ns(cfg_.timing.readout_timeout_s));
  // Sample k stamped t_k measured a(t_k - group_delay_s): a window is
  // looked for that much later on the samples' time base (0: as before).
  delay_ns_ = to_ns(cfg_.classical.group_delay_s);
  window_order_ = window_order(cfg_);
  // Qfusion mode waits for the samples past the window that its error terms
  // look at (prior_error.hpp): two for the second differences, three for the
  // fourth differences of the cubic order; both modes wait for the delay.
  hal::TimeNs lookahead_ns = 0;
  if (cfg_.mode == Mode::QFusion) {
    lookahead_ns = to_ns((window_order_ == WindowOrder::Cubic ? 3.5 : 2.5) / cfg_.classical.rate_hz);
  }
  classical_var_ = cfg_.classical.white_sigma * cfg_.classical.white_sigma;
  smooth_window_ = cfg_.mode == Mode::QFusion && cfg_.classical.window_smoother && classical_var_ > 0.0;
  learn_dynamics_ = smooth_window_ && cfg_.classical.dynamics_q <= 0.0;
  qfusion_mode_ = cfg_.mode == Mode::QFusion;
  blend_output_ = qfusion_mode_ && cfg_.filter.output_bias_tau_s > 0.0;
  converged_var_ = cfg_.filter.converged_sigma * cfg_.filter.converged_sigma;
  if (smooth_window_) {
    const ClassicalConfig& c = cfg_.classical;
    smoother_.configure(c.rate_hz, classical_var_, c.smoother_span_s, a.half_interrogation_s, c.max_gap_s);
    dynamics_.configure(c.rate_hz, classical_var_, kDynamicsLag_s, c.max_gap_s);
    // The smoother never averages over much more than its span: at this q
    // its time scale (sigma_c^2 / (f_s q))^(1/4) is the span.
    const double span = static_cast<double>(smoother_.span_samples()) / c.rate_hz;
    smoother_floor_q_ = classical_var_ / (c.rate_hz * span * span * span * span);
    if (c.dynamics_q > 0.0) smoother_.set_q(c.dynamics_q);
    // Shots wait for the span past the window's centre, and one sample more.
    const hal::TimeNs span_ns = to_ns((static_cast<double>(smoother_.span_samples()) + 1.5) / c.rate_hz);
    if (span_ns > lookahead_ns) lookahead_ns = span_ns;
  }
  shots_.set_lookahead(delay_ns_ + lookahead_ns);
  min_trigger_period_ns_ = to_ns(cfg_.timing.min_trigger_period_s);
  aiding_timeout_ns_ = to_ns(cfg_.timing.aiding_timeout_s);
  unknown_stamp_sigma_s_ = 1.0 / (cfg_.classical.rate_hz * dm::sqrt(12.0));
  refresh_output_sigma();
}

WindowOrder window_order(const EngineConfig& cfg) {
  // Cubic once a sample period is at most T (1 kHz for T = 1 ms): there its
  // own error on the vibration study's fastest tone (50 Hz, 5 m/s^2) is
  // below sigma_q where the linear one is 50x above it; at sparser rates
  // neither follows that tone and the cubic weights cost 14-16 % more white
  // noise on every shot (docs/method.md).
  if (cfg.mode != Mode::QFusion) return WindowOrder::Linear;
  return cfg.classical.rate_hz * cfg.atom.half_interrogation_s >= 1.0 ? WindowOrder::Cubic : WindowOrder::Linear;
}

void Engine::reacquire(double shift, TimeNs t) {
  filter_.reinflate(shift, t);
  ++counters_.fringe_reacquisitions;
  reacq_.begin();
  refresh_output_sigma();
}

// ------------------------------------------------------------------ shots

void Engine::on_trigger(const hal::ShotTrigger& trig) {
  if (!configured_) {
    ++counters_.events_unconfigured;
    return;
  }
  ++counters_.triggers_received;
  if (!time_in_range(trig.t) || (have_trigger_ && trig.t <= last_trigger_t_)) {
    ++counters_.triggers_dropped_time;
    return;
  }
  if (have_trigger_ && trig.t - last_trigger_t_ < min_trigger_period_ns_) {
    ++counters_.trigger_glitches;  // keep the first edge, ignore the bounce
    return;
  }
  service_pending(trig.t);
  if (have_trigger_) trigger_jitter_.add(trig.t - last_trigger_t_);
  if (shots_.open(trig) == nullptr) {
    ++counters_.triggers_overflow;
    return;
  }
  ++counters_.triggers_accepted;
  have_trigger_ = true;
  last_trigger_t_ = trig.t;
}

void Engine::on_readout(const hal::ShotReadout& r) {
  if (!configured_) {
    ++counters_.events_unconfigured;
    return;
  }
  ++counters_.readouts_received;
  const ReadoutMatch m = shots_.add_readout(r);
  switch (m) {
    case ReadoutMatch::Matched: ++counters_.readouts_matched; break;
    case ReadoutMatch::BadTime: ++counters_.readouts_no_trigger; return;
    case ReadoutMatch::NoTrigger: ++counters_.readouts_no_trigger; break;
    case ReadoutMatch::BadChannel: ++counters_.readouts_bad_channel; return;
    case ReadoutMatch::Late: ++counters_.readouts_late; break;
    case ReadoutMatch::Duplicate: ++counters_.readouts_duplicate; break;
  }
  service_pending(r.t_rx);
}

void Engine::flush() {
  while (PendingShot* p = shots_.oldest()) {
    if (p->readout_mask != 0) {
      process_shot(*p);
    } else {
      close_missing(*p);
    }
  }
}

void Engine::service_pending(TimeNs now) {
  // Shots close in trigger order, so the filter timeline only moves forward.
  while (PendingShot* p = shots_.oldest()) {
    if (shots_.complete(*p, ring_)) {
      process_shot(*p);
    } else if (shots_.timed_out(*p, now)) {
      if (p->readout_mask != 0) {
        process_shot(*p);  // a partial pair, or no classical cover: decided there
      } else {
        close_missing(*p);
      }
    } else {
      break;
    }
  }
}

void Engine::process_shot(PendingShot& p) {
  const Prior prior = make_prior(p.trigger.t);
  CombinedShot shot;
  if (!prior.ok) {
    shot.res.decision = ShotDecision::RejectedNoClassical;
  } else {
    shot = combine_channels(cfg_, resolvers_, p.readouts, p.readout_mask, ShotPrior{prior.a_prior, prior.var_prior});
  }
  const bool suspect = refuse_suspect_fit(shot.res, shot.used_mask);
  const double innovation = update_filter(p, prior, shot.res, shot.used_mask);
  ++counters_.shots[static_cast<int>(shot.res.decision)];
  const bool after_refusal = reacq_.streak() > 0;
  if (!suspect) track_refusals(p, prior, shot.res);
  if (track_fringe_) track_fringe(p, prior, shot.res, after_refusal || suspect);
  refresh_output_sigma();
  publish_shot(p, prior, shot.res, shot.used_mask, innovation);
  shots_.close(p, false);
}

void Engine::close_missing(PendingShot& p) {
  ++counters_.shots[static_cast<int>(ShotDecision::MissingReadout)];
  Resolution res;
  res.decision = ShotDecision::MissingReadout;
  publish_shot(p, Prior{}, res, 0, 0.0);
  shots_.close(p, true);
}

}  // namespace qfusion::core
