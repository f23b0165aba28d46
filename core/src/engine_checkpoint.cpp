// The engine's side of checkpoints (checkpoint.hpp): filling a snapshot and
// restoring or resuming from one. The filter state is copied by its named
// indices (filter_state.hpp), P row-major; the fringe trackers' likewise
// (fringe_tracker.hpp: O, C, dO/dt, dC/dt).
#include "qfusion/core/engine.hpp"
#include "qfusion/core/filter_state.hpp"

namespace qfusion::core {
namespace {

void save(const FringeTracker& f, const FringeResolver& r, FringeSnapshot& s) {
  for (int i = 0; i < FringeTracker::kStates; ++i) {
    s.x[i] = f.state()(i);
    for (int j = 0; j < FringeTracker::kStates; ++j) s.P[i * FringeTracker::kStates + j] = f.covariance()(i, j);
  }
  s.started = f.started() ? 1 : 0;
  s.outlier_run = static_cast<std::uint8_t>(f.outlier_run());
  s.t_s = f.last_t_s();
  s.offset = r.model().offset();
  s.contrast = r.model().contrast();
  s.var_offset = r.fringe_var_offset();
  s.var_contrast = r.fringe_var_contrast();
  s.cov = r.fringe_cov();
}

void load(const FringeSnapshot& s, FringeTracker& f) {
  FringeTracker::Vec x;
  FringeTracker::Mat P;
  for (int i = 0; i < FringeTracker::kStates; ++i) {
    x(i) = s.x[i];
    for (int j = 0; j < FringeTracker::kStates; ++j) P(i, j) = s.P[i * FringeTracker::kStates + j];
  }
  f.set_state(x, P);
  f.set_outlier_run(s.outlier_run);
}

void save(const StampJitter& j, JitterSnapshot& s) {
  s.n = j.count();
  s.mean_s = j.mean_s();
  s.var_s2 = j.var_s2();
  s.skip_next = j.skip_next() ? 1 : 0;
}

}  // namespace

void Engine::restore_filter(const BiasFilter::Vec& x, const BiasFilter::Mat& P) {
  filter_.set_state(x, P);
  refresh_output_sigma();
}

void Engine::snapshot(EngineSnapshot& s) const {
  s = EngineSnapshot{};
  s.identity = identity_of(cfg_);
  s.config_hash = identity_hash(s.identity);
  s.engine_t_ns = last_classical_t_ > last_trigger_t_ ? last_classical_t_ : last_trigger_t_;
  const BiasFilter::Vec& x = filter_.state();
  const BiasFilter::Mat& P = filter_.covariance();
  for (int i = 0; i < state::kCount; ++i) {
    s.x[i] = x(i);
    for (int j = 0; j < state::kCount; ++j) s.P[state::flat(i, j)] = P(i, j);
  }
  s.filter_started = filter_started_ ? 1 : 0;
  s.filter_t_ns = filter_t_;
  s.have_accepted_shot = have_accepted_shot_ ? 1 : 0;
  s.last_accepted_t_ns = last_accepted_t_;
  s.last_fringe = last_fringe_;
  s.shots_accepted = counters_.shot_count(hal::ShotDecision::Accepted);
  if (track_fringe_) {
    for (int ch = 0; ch < cfg_.atom.channels; ++ch) save(fringe_[ch], resolvers_[ch], s.fringe[ch]);
  }
  s.phase_n = phase_diversity_.count();
  s.phase_cos = phase_diversity_.mean_cos();
  s.phase_sin = phase_diversity_.mean_sin();
  save(classical_jitter_, s.classical_jitter);
  save(trigger_jitter_, s.trigger_jitter);
  if (smooth_window_) save_smoother(s.smoother);
  s.blend_have = blend_started_ ? 1 : 0;
  s.blend_bias = blend_bias_;
  s.blend_t_ns = blend_t_;
  s.have_classical = have_classical_ ? 1 : 0;
  s.last_classical_t_ns = last_classical_t_;
  s.last_classical_seq = last_classical_seq_;
  s.last_classical_accel = last_classical_accel_;
  s.have_trigger = have_trigger_ ? 1 : 0;
  s.last_trigger_t_ns = last_trigger_t_;
  s.pending_shots = static_cast<std::uint8_t>(shots_.pending_count());
  s.nav_started = nav_.started() ? 1 : 0;
  s.nav_t_ns = nav_.last_t();
  s.nav_a = nav_.last_accel();
  s.nav_v = nav_.velocity();
  s.nav_p = nav_.position();
}

bool Engine::resume(const EngineSnapshot& s, double outage_s) {
  if (!configured_ || !check_compatible(s, cfg_).ok) return false;
  BiasFilter::Vec x;
  BiasFilter::Mat P;
  for (int i = 0; i < state::kCount; ++i) {
    x(i) = s.x[i];
    for (int j = 0; j < state::kCount; ++j) P(i, j) = s.P[state::flat(i, j)];
  }
  filter_.set_state(x, P);
  // The outage is prediction like any gap between shots; it does not move
  // the (new) time base, which starts at the next shot.
  if (outage_s > 0.0) filter_.predict(outage_s);
  filter_started_ = false;
  filter_t_ = 0;
  have_accepted_shot_ = false;
  last_accepted_t_ = 0;
  last_fringe_ = s.last_fringe;
  // The fringe estimate is kept; its covariance grows over the outage by the
  // tracker's own model, as for a gap between shots, and the resolver gets
  // the wider one. The levels are not moved along their rates: a rate is
  // learnt while the sensor runs (a warming cloud, a fading laser) and says
  // little about an outage, and carried over hours it could take the
  // contrast out of its range. The tracker's time base restarts with the
  // next shot, like the filter's.
  if (track_fringe_) {
    for (int ch = 0; ch < cfg_.atom.channels; ++ch) {
      FringeTracker& f = fringe_[ch];
      load(s.fringe[ch], f);
      if (outage_s > 0.0) {
        const FringeTracker::Vec kept = f.state();
        f.predict(outage_s);
        f.set_state(kept, f.covariance());
      }
      f.set_time(false, 0.0);
      set_fringe(ch);
    }
  }
  // The stamp-jitter estimates start again: they describe the previous
  // run's backend and clock mapping, and a restart may bring another rate,
  // whose intervals the old mean would refuse as outliers (prior_error.cpp:
  // outside 0.5..1.5 times the mean) for good. Until 16 intervals are in
  // (0.08 s of classical samples, 16 shots) the configured floors apply.
  classical_jitter_.clear();
  phase_diversity_.clear();  // the platform may be still or moving now: learnt again
  trigger_jitter_.clear();
  // The smoother keeps what it learnt of the platform (its q and the
  // estimate); its forward filter and blocks start on the new stream.
  if (smooth_window_) {
    DynamicsState d = dynamics_.state();
    d.blocks = s.smoother.dyn_blocks;
    d.q_hat = s.smoother.dyn_q;
    dynamics_.set_state(d);
    dynamics_.restart_blocks();
    smoother_.set_q(s.smoother.q);
  }
  // The output blend is not checkpointed: it starts again at the filter's
  // bias (engine_output.cpp), a step of at most the blend's lag.
  blend_started_ = false;
  refresh_output_sigma();
  return true;
}

bool Engine::restore(const EngineSnapshot& s) {
  if (!resume(s, 0.0)) return false;
  filter_started_ = s.filter_started != 0;
  filter_t_ = s.filter_t_ns;
  have_accepted_shot_ = s.have_accepted_shot != 0;
  last_accepted_t_ = s.last_accepted_t_ns;
  have_classical_ = s.have_classical != 0;
  last_classical_t_ = s.last_classical_t_ns;
  // The ring stays in time order (ClassicalRing::last_at_or_before bisects
  // it): samples of this engine's own past at or after the restored time go.
  if (ring_.size() > 0 && (!have_classical_ || ring_.newest().t >= last_classical_t_)) ring_.clear();
  last_classical_seq_ = s.last_classical_seq;
  last_classical_accel_ = s.last_classical_accel;
  have_trigger_ = s.have_trigger != 0;
  last_trigger_t_ = s.last_trigger_t_ns;
  nav_.set_state(s.nav_started != 0, s.nav_t_ns, s.nav_a, s.nav_v, s.nav_p);
  nav_sigma_.set_unknown();  // not in a checkpoint (docs/checkpoints.md): not available on the wire
  // Exactly as taken: the tracker (resume() restarted its time base) and
  // the estimate in use, which can be older than the tracker's state.
  if (track_fringe_) {
    for (int ch = 0; ch < cfg_.atom.channels; ++ch) {
      const FringeSnapshot& f = s.fringe[ch];
      load(f, fringe_[ch]);
      fringe_[ch].set_time(f.started != 0, f.t_s);
      models_[ch].set_fringe(f.offset, f.contrast);
      resolvers_[ch].set_fringe(f.offset, f.contrast, f.var_offset, f.var_contrast, f.cov);
    }
  }
  classical_jitter_.set_state(s.classical_jitter.n, s.classical_jitter.mean_s, s.classical_jitter.var_s2,
                              s.classical_jitter.skip_next != 0);
  trigger_jitter_.set_state(s.trigger_jitter.n, s.trigger_jitter.mean_s, s.trigger_jitter.var_s2,
                            s.trigger_jitter.skip_next != 0);
  if (smooth_window_) restore_smoother(s.smoother);
  phase_diversity_.set_state(s.phase_n, s.phase_cos, s.phase_sin);
  // The blend as it was (the counters restart at 0, so does the
  // re-acquisition count it compares with).
  blend_started_ = s.blend_have != 0;
  blend_bias_ = s.blend_bias;
  blend_t_ = s.blend_t_ns;
  blend_reacq_seen_ = 0;
  return true;
}

void Engine::save_smoother(SmootherSnapshot& w) const {
  w.q = smoother_.q();
  const SmootherForward& f = smoother_.forward_state();
  w.fwd_have = f.have;
  w.fwd_t_ns = f.t_ns;
  w.fwd_n = f.n;
  w.fwd_a = f.a;
  w.fwd_j = f.j;
  w.fwd_nis = f.nis;
  const DynamicsState& d = dynamics_.state();
  w.dyn_blocks = d.blocks;
  w.dyn_q = d.q_hat;
  w.dyn_count = d.count;
  w.dyn_sum = d.sum;
  w.dyn_means = d.means;
  w.dyn_m0 = d.m0;
  w.dyn_m1 = d.m1;
  w.dyn_have_t = d.have_t;
  w.dyn_last_t_ns = d.last_t_ns;
}

void Engine::restore_smoother(const SmootherSnapshot& w) {
  // After resume(): the gains are set, the forward filter is put back.
  smoother_.set_forward_state({w.fwd_have, w.fwd_t_ns, w.fwd_n, w.fwd_a, w.fwd_j, w.fwd_nis});
  dynamics_.set_state({w.dyn_blocks, w.dyn_q, w.dyn_count, w.dyn_sum, w.dyn_means, w.dyn_m0, w.dyn_m1,
                       w.dyn_have_t, w.dyn_last_t_ns});
}

}  // namespace qfusion::core
