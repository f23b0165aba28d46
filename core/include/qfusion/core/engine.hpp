// The fusion engine: steps the classical prediction, the fringe resolver, the
// bias filter and the 1D navigation on HAL events, and publishes a FusedOutput
// per classical sample and a ShotStatus per shot to a sink.
//
// Inputs must arrive in timestamp order per stream (the backend's job); the
// engine counts and reacts to anything else. After construction it does not
// allocate, throw, or touch the OS: the same event sequence gives the same
// outputs, bit for bit.
//
// The engine orchestrates; each step is its own part (docs/method.md, "How
// the engine is built"): ClassicalChecks, ShotMatcher, combine_channels,
// FringeReacquisition, with the BiasFilter, the resolvers and Nav1D.
#pragma once

#include <cstdint>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/bias_filter.hpp"
#include "qfusion/core/channel_combiner.hpp"
#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/classical_checks.hpp"
#include "qfusion/core/classical_window.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/core/dynamics_estimate.hpp"
#include "qfusion/core/fringe_reacquisition.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/core/fringe_tracker.hpp"
#include "qfusion/core/nav1d.hpp"
#include "qfusion/core/nav_sigma.hpp"
#include "qfusion/core/phase_diversity.hpp"
#include "qfusion/core/prior_error.hpp"
#include "qfusion/core/shot_matcher.hpp"
#include "qfusion/core/window_smoother.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::core {

// How a configuration's classical samples are interpolated over a shot's
// window: linear in paper mode and for sparse samples, cubic once the sample
// period is at most the half interrogation time (docs/method.md).
WindowOrder window_order(const EngineConfig& cfg);

class Engine {
 public:
  static constexpr int kMaxPendingShots = ShotMatcher::kMaxPending;

  // An invalid configuration leaves the engine refusing every input (counted
  // in events_unconfigured); check validate(cfg) or configured() first.
  Engine(const EngineConfig& cfg, hal::OutputSink& sink);

  void on_classical(const hal::ClassicalSample& s);
  // on_event for each of n events in order (a batch frame's samples: one
  // call instead of n; engine_classical.cpp).
  void on_events(const hal::InputEvent* events, std::size_t n);
  void on_trigger(const hal::ShotTrigger& trig);
  void on_readout(const hal::ShotReadout& r);
  void on_event(const hal::InputEvent& ev);

  // Closes every pending shot (end of a run or log): complete ones are
  // processed, incomplete ones end as MissingReadout.
  void flush();

  bool configured() const { return configured_; }
  const EngineConfig& config() const { return cfg_; }
  const EngineCounters& counters() const { return counters_; }
  const BiasFilter& filter() const { return filter_; }
  const Nav1D& nav() const { return nav_; }
  // The navigation's 1-sigma (nav_sigma.hpp), as of the last fused output,
  // propagated only after track_nav_sigma(true) (a navigation output asks
  // for it; until then it stays as it was: zero from the start, or unknown
  // after a restore).
  const NavSigma& nav_sigma() const { return nav_sigma_; }
  void track_nav_sigma(bool on) { nav_sigma_on_ = on; }
  // Resets the navigation origin: at the next classical sample the engine
  // processes (after its integration step) the position and its sigma become
  // 0; velocity and its sigma stay. Several requests before that sample are
  // one reset. Not in checkpoints (nor the count).
  void request_nav_reset() { nav_reset_pending_ = true; }
  std::uint64_t nav_resets() const { return nav_resets_; }  // resets applied
  const AtomModel& atom_model(int channel) const { return models_[channel]; }
  const FringeResolver& resolver(int channel) const { return resolvers_[channel]; }

  // Reports every bias-filter step to observer (filter_observer.hpp), with
  // the engine time of the step; nullptr: none. For offline tools.
  void set_filter_observer(FilterObserver* observer) { filter_.set_observer(observer); }

  // Restores a checkpointed filter state (bias, scale factor, covariance).
  void restore_filter(const BiasFilter::Vec& x, const BiasFilter::Mat& P);

  // Checkpoints (core/checkpoint.hpp). snapshot() fills everything except
  // wall_ns and sequence, which are the platform's.
  void snapshot(EngineSnapshot& out) const;
  // Same time base (a test, a replay): continues exactly as the engine the
  // snapshot came from, provided no shot was pending when it was taken.
  // Both return false and change nothing when the snapshot does not match
  // this engine's configuration (check_compatible) or it is unconfigured.
  bool restore(const EngineSnapshot& s);
  // After a restart, on a new time base: the estimates, covariance and last
  // fringe are restored, the covariance is propagated over outage_s with the
  // filter's own process model (the caller caps outage_s); the filter time
  // base, the streams and the navigation start afresh, and quantum aiding is
  // reported missing until a new shot is accepted.
  bool resume(const EngineSnapshot& s, double outage_s);

 private:
  // The classical prediction for a shot and the prior it gives the resolvers.
  struct Prior {
    bool ok = false;
    double a_c_raw = 0.0;   // classical prediction before correction
    double var_c = 0.0;     // its noise variance
    double a_prior = 0.0;   // prior for the resolver
    double var_prior = 0.0;
    PriorErrorTerms errors{};  // the parts of var_c beyond the white noise (qfusion mode)
  };

  // Classical sample, in order (engine.cpp): stream continuity, the checks
  // (classical_checks.hpp) and their reaction, then the output.
  void classical_step(const hal::ClassicalSample& s);  // on_classical's body (engine_classical.cpp)
  void event_step(const hal::InputEvent& ev);          // on_event's body
  std::uint16_t check_stream(const hal::ClassicalSample& s);
  double condition_classical(const hal::ClassicalSample& s, std::uint16_t& flags, bool& valid);
  // Output correction (paper eq 3.5 with the scale factor, engine_output.cpp):
  // a_out = (a_c - b)/(1 + s), sigma^2 = (var(b)(t) + sigma_c^2)/(1 + s)^2.
  void publish_fused(const hal::ClassicalSample& s, double accel, std::uint16_t flags);

  // Shot, in order (engine.cpp): close what is due, predict the filter to
  // the shot centre and form the prior, combine the channels
  // (channel_combiner.hpp); then (engine_update.cpp) the suspect-prior rule,
  // the filter update (the paper's step 4, Fig. 2: measurement z = a_c - a_q
  // of the classical model eq 3.6) and the refusal run
  // (fringe_reacquisition.hpp); then the status (engine_output.cpp).
  void service_pending(hal::TimeNs now);
  void process_shot(PendingShot& p);
  void close_missing(PendingShot& p);
  Prior make_prior(hal::TimeNs t0);
  // The smoother's prediction replaces the interpolating one (in pr) where
  // its model holds and its variance is the smaller (window_smoother.hpp).
  void smooth_prior(hal::TimeNs t0, const PriorErrorInputs& in, double& a_c, Prior& pr);
  bool refuse_suspect_fit(Resolution& res, std::uint8_t& used_mask);
  double update_filter(const PendingShot& p, const Prior& prior, Resolution& res, std::uint8_t& used_mask);
  void track_refusals(const PendingShot& p, const Prior& prior, const Resolution& res);
  // The fringe offset and contrast from this shot's signals against the prior
  // phase (fringe_tracker.hpp), into the models and resolvers.
  void track_fringe(const PendingShot& p, const Prior& prior, const Resolution& res, bool after_refusal);
  void set_fringe(int ch);
  // The bias moved by shift at time t, its variance re-inflated: re-acquire the fringe.
  void reacquire(double shift, hal::TimeNs t);
  void publish_shot(const PendingShot& p, const Prior& prior, const Resolution& res,
                    std::uint8_t used_mask, double innovation);
  void refresh_output_sigma();
  void save_smoother(SmootherSnapshot& w) const;
  void restore_smoother(const SmootherSnapshot& w);
  // The bias the acceleration output applies: the filter's, or with
  // filter.output_bias_tau_s > 0 its first-order blend (engine_classical.cpp).
  double output_bias(hal::TimeNs t);

  EngineConfig cfg_;
  hal::OutputSink& sink_;
  bool configured_ = false;

  AtomModel models_[kMaxChannels]{};
  FringeResolver resolvers_[kMaxChannels]{};
  FringeTracker fringe_[kMaxChannels]{};
  bool track_fringe_ = false;
  PhaseDiversity phase_diversity_{};
  BiasFilter filter_{};
  Nav1D nav_{};
  NavSigma nav_sigma_{};
  bool nav_sigma_on_ = false;
  bool nav_reset_pending_ = false;
  std::uint64_t nav_resets_ = 0;
  ClassicalRing ring_{};
  WindowSmoother smoother_{};
  DynamicsEstimate dynamics_{};
  bool smooth_window_ = false;  // qfusion mode with classical.window_smoother
  bool learn_dynamics_ = false; // smooth_window_ and classical.dynamics_q <= 0: q is learnt
  bool qfusion_mode_ = false;   // cfg_.mode == Mode::QFusion, read per sample
  bool blend_output_ = false;   // qfusion_mode_ and filter.output_bias_tau_s > 0: the output bias is blended
  double converged_var_ = 0.0;  // filter.converged_sigma^2
  double smoother_floor_q_ = 0.0;
  StampJitter classical_jitter_{};
  StampJitter trigger_jitter_{};
  ClassicalChecks checks_{};
  ShotMatcher shots_{};
  FringeReacquisition reacq_{};
  EngineCounters counters_{};

  // Timing in integer nanoseconds, derived once from the configuration.
  hal::TimeNs two_T_ns_ = 0;
  hal::TimeNs max_gap_ns_ = 0;
  hal::TimeNs min_trigger_period_ns_ = 0;
  hal::TimeNs aiding_timeout_ns_ = 0;
  hal::TimeNs delay_ns_ = 0;  // classical.group_delay_s
  WindowOrder window_order_ = WindowOrder::Linear;

  // Classical stream state.
  bool have_classical_ = false;
  hal::TimeNs last_classical_t_ = 0;
  std::uint32_t last_classical_seq_ = 0;
  double last_classical_accel_ = 0.0;

  // Trigger stream state.
  bool have_trigger_ = false;
  hal::TimeNs last_trigger_t_ = 0;

  // Filter timeline and output summary, refreshed after every shot.
  bool filter_started_ = false;
  hal::TimeNs filter_t_ = 0;
  bool have_accepted_shot_ = false;
  hal::TimeNs last_accepted_t_ = 0;
  std::int32_t last_fringe_ = 0;
  double out_bias_ = 0.0;
  double out_scale_ = 0.0;
  double out_bias_var_ = 0.0;
  double out_bias_var_rate_ = 0.0;
  double out_inv_gain_ = 1.0;  // 1 / (1 + s)
  // Output blend (filter.output_bias_tau_s > 0): the bias the acceleration
  // output applies, the time it was last moved, and the blend factor for
  // the last sample interval (recomputed only when the interval changes).
  bool blend_started_ = false;
  double blend_bias_ = 0.0;
  hal::TimeNs blend_t_ = 0;
  hal::TimeNs blend_dt_ns_ = 0;
  double blend_alpha_ = 0.0;
  std::uint64_t blend_reacq_seen_ = 0;  // counters_.fringe_reacquisitions last seen
  double classical_var_ = 0.0;
  double unknown_stamp_sigma_s_ = 0.0;  // stamp jitter assumed until it is measured
};

}  // namespace qfusion::core
