// The engine's side of checkpoints (checkpoint.hpp): filling a snapshot and
// restoring or resuming from one. The filter state is copied by its named
// indices (filter_state.hpp), P row-major.
#include "qfusion/core/engine.hpp"
#include "qfusion/core/filter_state.hpp"

namespace qfusion::core {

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
  last_classical_seq_ = s.last_classical_seq;
  last_classical_accel_ = s.last_classical_accel;
  have_trigger_ = s.have_trigger != 0;
  last_trigger_t_ = s.last_trigger_t_ns;
  nav_.set_state(s.nav_started != 0, s.nav_t_ns, s.nav_a, s.nav_v, s.nav_p);
  return true;
}

}  // namespace qfusion::core
