#include "qfusion/core/engine.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

using hal::ShotDecision;
using hal::TimeNs;

TimeNs to_ns(double seconds) { return static_cast<TimeNs>(dm::round_half_away(seconds * 1e9)); }

double abs_d(double x) { return x < 0.0 ? -x : x; }

// Input times beyond +-2^62 ns (146 years) are refused like out-of-order
// ones, so the difference of two accepted times, or one plus a configured
// window (<= 1e6 s), always fits in int64 (docs/fuzzing.md, finding 1).
constexpr TimeNs kMaxAbsTime = (TimeNs{1} << 62) - 1;
bool time_ok(TimeNs t) { return t >= -kMaxAbsTime && t <= kMaxAbsTime; }

// The paper's switching rule for a quadrature pair: the sensor on the linear
// part of its fringe has |S| < N sqrt(2)/2.
constexpr double kSwitchThreshold = 0.70710678118654752440;

}  // namespace

Engine::Engine(const EngineConfig& cfg, hal::OutputSink& sink) : cfg_(cfg), sink_(sink) {
  configured_ = validate(cfg).ok;
  if (!configured_) return;
  const AtomConfig& a = cfg_.atom;
  for (int ch = 0; ch < a.channels; ++ch) {
    models_[ch] = AtomModel(a.wavelength_m, a.half_interrogation_s, a.phi0_rad[ch], a.contrast, a.offset);
    resolvers_[ch] = FringeResolver(models_[ch], cfg_.mode, cfg_.quantum, cfg_.resolver, a.atoms_nominal);
  }
  filter_ = BiasFilter(cfg_.filter);
  two_T_ns_ = to_ns(2.0 * a.half_interrogation_s);
  max_gap_ns_ = to_ns(cfg_.classical.max_gap_s);
  readout_timeout_ns_ = to_ns(cfg_.timing.readout_timeout_s);
  min_trigger_period_ns_ = to_ns(cfg_.timing.min_trigger_period_s);
  max_latency_ns_ = to_ns(cfg_.timing.max_readout_latency_s);
  aiding_timeout_ns_ = to_ns(cfg_.timing.aiding_timeout_s);
  classical_var_ = cfg_.classical.white_sigma * cfg_.classical.white_sigma;
  refresh_output_sigma();
}

void Engine::on_event(const hal::InputEvent& ev) {
  switch (ev.kind) {
    case hal::InputEvent::Kind::Classical: on_classical(ev.classical); break;
    case hal::InputEvent::Kind::Trigger: on_trigger(ev.trigger); break;
    case hal::InputEvent::Kind::Readout: on_readout(ev.readout); break;
  }
}

// ---------------------------------------------------------------- classical

void Engine::on_classical(const hal::ClassicalSample& s) {
  if (!configured_) {
    ++counters_.events_unconfigured;
    return;
  }
  ++counters_.classical_received;
  if (!time_ok(s.t) || (have_classical_ && s.t <= last_classical_t_)) {
    ++counters_.classical_dropped_time;  // no valid place in time: drop
    return;
  }
  std::uint16_t flags = 0;
  if (have_classical_) {
    const std::uint32_t missed = s.seq - last_classical_seq_ - 1u;  // wraps like the counter
    if (missed != 0u && missed < 0x80000000u) {
      counters_.classical_seq_gaps += missed;
      flags |= hal::fused_flags::kClassicalGap;
    }
    if (s.t - last_classical_t_ > max_gap_ns_) {
      ++counters_.classical_time_gaps;
      flags |= hal::fused_flags::kClassicalGap;
    }
  }

  double accel = s.accel;
  bool valid = true;
  if (!dm::is_finite(accel)) {
    ++counters_.classical_held_nonfinite;
    accel = last_classical_accel_;
    valid = false;
    flags |= hal::fused_flags::kHeld;
  } else if (abs_d(accel) > cfg_.classical.range) {
    ++counters_.classical_held_range;
    accel = last_classical_accel_;
    valid = false;
    flags |= hal::fused_flags::kHeld;
  } else {
    ++counters_.classical_accepted;
  }
  if (s.status & hal::classical_status::kSaturated) {
    ++counters_.classical_saturated;
    valid = false;  // a clipped reading must not resolve a fringe
    flags |= hal::fused_flags::kClassicalSaturated;
  }

  have_classical_ = true;
  last_classical_t_ = s.t;
  last_classical_seq_ = s.seq;
  last_classical_accel_ = accel;
  ring_.push({s.t, accel, valid});

  // A shot whose window this sample closes is resolved first, so this output
  // already carries the new bias.
  if (pending_count_ > 0) service_pending(s.t);

  hal::FusedOutput out;
  out.t = s.t;
  out.seq = s.seq;
  out.accel = (accel - out_bias_) * out_inv_gain_;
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
  out.flags = flags;
  sink_.on_fused(out);
}

// ------------------------------------------------------------------ shots

void Engine::on_trigger(const hal::ShotTrigger& trig) {
  if (!configured_) {
    ++counters_.events_unconfigured;
    return;
  }
  ++counters_.triggers_received;
  if (!time_ok(trig.t) || (have_trigger_ && trig.t <= last_trigger_t_)) {
    ++counters_.triggers_dropped_time;
    return;
  }
  if (have_trigger_ && trig.t - last_trigger_t_ < min_trigger_period_ns_) {
    ++counters_.trigger_glitches;  // keep the first edge, ignore the bounce
    return;
  }
  service_pending(trig.t);
  PendingShot* slot = nullptr;
  for (auto& p : pending_) {
    if (!p.used) {
      slot = &p;
      break;
    }
  }
  if (slot == nullptr) {
    ++counters_.triggers_overflow;
    return;
  }
  ++counters_.triggers_accepted;
  have_trigger_ = true;
  last_trigger_t_ = trig.t;
  *slot = PendingShot{};
  slot->used = true;
  slot->trigger = trig;
  ++pending_count_;
}

void Engine::on_readout(const hal::ShotReadout& r) {
  if (!configured_) {
    ++counters_.events_unconfigured;
    return;
  }
  ++counters_.readouts_received;
  if (!time_ok(r.t_rx)) {
    ++counters_.readouts_no_trigger;  // no accepted trigger is that far away
    return;
  }
  if (r.channel >= cfg_.atom.channels) {
    ++counters_.readouts_bad_channel;
    return;
  }
  PendingShot* shot = nullptr;
  for (auto& p : pending_) {
    if (p.used && p.trigger.seq == r.seq) {
      shot = &p;
      break;
    }
  }
  if (shot == nullptr) {
    const ClosedShot* closed = find_closed(r.seq);
    if (closed == nullptr) {
      ++counters_.readouts_no_trigger;
    } else if (closed->timed_out) {
      ++counters_.readouts_late;
    } else {
      ++counters_.readouts_duplicate;
    }
  } else if (r.t_rx < shot->trigger.t + two_T_ns_) {
    ++counters_.readouts_no_trigger;  // before its shot ended: not this trigger's
  } else if (r.t_rx - shot->trigger.t > max_latency_ns_) {
    ++counters_.readouts_late;
  } else if (shot->readout_mask & (1u << r.channel)) {
    ++counters_.readouts_duplicate;
  } else {
    ++counters_.readouts_matched;
    shot->readouts[r.channel] = r;
    shot->readout_mask = static_cast<std::uint8_t>(shot->readout_mask | (1u << r.channel));
  }
  service_pending(r.t_rx);
}

void Engine::flush() {
  while (PendingShot* p = oldest_pending()) {
    if (p->readout_mask != 0) {
      process_shot(*p);
    } else {
      close_missing(*p);
    }
  }
}

Engine::PendingShot* Engine::oldest_pending() {
  PendingShot* oldest = nullptr;
  for (auto& p : pending_) {
    if (p.used && (oldest == nullptr || p.trigger.t < oldest->trigger.t)) oldest = &p;
  }
  return oldest;
}

bool Engine::shot_ready(const PendingShot& p) const {
  const auto all = static_cast<std::uint8_t>((1u << cfg_.atom.channels) - 1u);
  return p.readout_mask == all && ring_.size() > 0 &&
         ring_.newest().t >= p.trigger.t + two_T_ns_;
}

void Engine::service_pending(TimeNs now) {
  // Shots close in trigger order, so the filter timeline only moves forward.
  while (PendingShot* p = oldest_pending()) {
    if (shot_ready(*p)) {
      process_shot(*p);
    } else if (now - p->trigger.t > readout_timeout_ns_) {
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

Engine::Prior Engine::make_prior(TimeNs t0) {
  Prior pr;
  const TimeNs t_mid = t0 + two_T_ns_ / 2;
  if (filter_started_) {
    if (t_mid > filter_t_) {
      filter_.predict(static_cast<double>(t_mid - filter_t_) * 1e-9);
      filter_t_ = t_mid;
    }
  } else {
    filter_started_ = true;
    filter_t_ = t_mid;
  }

  WindowPrediction wp;
  if (cfg_.mode == Mode::Paper) {
    wp = ring_.nearest(t_mid, max_gap_ns_);  // the raw a_c of eq 3.3
    pr.var_c = classical_var_;
  } else {
    wp = ring_.predict_window(t0, two_T_ns_, max_gap_ns_);
    const double ps = cfg_.classical.prediction_sigma;
    pr.var_c = classical_var_ * wp.weight_sq_sum + ps * ps;
  }
  if (!wp.ok) return pr;
  pr.ok = true;
  pr.a_c_raw = wp.accel;
  if (cfg_.mode == Mode::Paper) {
    pr.a_prior = wp.accel;
    pr.var_prior = pr.var_c;
  } else {
    // Bias- and scale-corrected prior: a = (a_c - b) / (1 + s).
    const double g = 1.0 + filter_.scale_factor();
    pr.a_prior = (wp.accel - filter_.bias()) / g;
    pr.var_prior = (filter_.measurement_prediction_variance(pr.a_prior) + pr.var_c) / (g * g);
  }
  return pr;
}

Resolution Engine::resolve_channel(const PendingShot& p, int ch, const Prior& prior) const {
  const hal::ShotReadout& rd = p.readouts[ch];
  // atoms == 0 means "not reported" (the nominal N is used); a negative or
  // fractional atom number, or a signal far outside [-1, 1], is not a fringe
  // reading and may not reach the resolver.
  const bool atoms_ok = rd.atoms == 0.0 || rd.atoms >= 1.0;
  if (!dm::is_finite(rd.signal) || !dm::is_finite(rd.atoms) || !atoms_ok ||
      abs_d(rd.signal) > 1.5) {
    Resolution bad;
    bad.decision = ShotDecision::RejectedBadReadout;
    return bad;
  }
  return resolvers_[ch].resolve(rd.signal, rd.atoms, prior.a_prior, prior.var_prior);
}

Resolution Engine::resolve_channels(const PendingShot& p, const Prior& prior,
                                    std::uint8_t& used_mask) const {
  used_mask = 0;
  const int channels = cfg_.atom.channels;
  if (channels == 1 || cfg_.dual == DualCombine::Switch) {
    // One channel: the only one, or the pair member on the linear part.
    int pick = -1;
    double best_x = 2.0;
    for (int ch = 0; ch < channels; ++ch) {
      if (!(p.readout_mask & (1u << ch))) continue;
      const double x = abs_d(models_[ch].normalised(p.readouts[ch].signal));
      if (pick < 0 || x < best_x) {
        pick = ch;
        best_x = dm::is_finite(x) ? x : 2.0;
      }
    }
    if (pick < 0) {
      Resolution none;
      none.decision = ShotDecision::MissingReadout;
      return none;
    }
    (void)kSwitchThreshold;  // at most one of a quadrature pair is below it
    used_mask = static_cast<std::uint8_t>(1u << pick);
    return resolve_channel(p, pick, prior);
  }

  // Weighted: resolve each, fuse the accepted ones by inverse variance.
  Resolution res[kMaxChannels];
  int accepted = 0;
  int first = -1;
  for (int ch = 0; ch < channels; ++ch) {
    if (!(p.readout_mask & (1u << ch))) continue;
    res[ch] = resolve_channel(p, ch, prior);
    if (first < 0) first = ch;
    if (res[ch].decision == ShotDecision::Accepted) {
      ++accepted;
      used_mask = static_cast<std::uint8_t>(used_mask | (1u << ch));
    }
  }
  if (first < 0) {
    Resolution none;
    none.decision = ShotDecision::MissingReadout;
    return none;
  }
  if (accepted == 0) return res[first];
  if (accepted == 1) return res[used_mask == 1u ? 0 : 1];

  const Resolution& r0 = res[0];
  const Resolution& r1 = res[1];
  const double d = r0.a_q - r1.a_q;
  const double vsum = r0.var_q + r1.var_q;
  if (cfg_.mode == Mode::QFusion &&
      !(d * d <= cfg_.resolver.residual_sigma * cfg_.resolver.residual_sigma * vsum)) {
    Resolution bad = r0.var_q <= r1.var_q ? r0 : r1;
    bad.decision = ShotDecision::RejectedInconsistent;
    used_mask = 0;
    return bad;
  }
  const double w0 = 1.0 / r0.var_q, w1 = 1.0 / r1.var_q;
  Resolution fused = r0.var_q <= r1.var_q ? r0 : r1;  // (s, n) of the sharper one
  fused.var_q = 1.0 / (w0 + w1);
  fused.a_q = (w0 * r0.a_q + w1 * r1.a_q) * fused.var_q;
  fused.residual = fused.a_q - prior.a_prior;
  const double pw = r0.p_wrong + r1.p_wrong;  // union bound
  fused.p_wrong = pw < 1.0 ? pw : 1.0;
  fused.margin = r0.margin < r1.margin ? r0.margin : r1.margin;
  return fused;
}

void Engine::process_shot(PendingShot& p) {
  const Prior prior = make_prior(p.trigger.t);
  std::uint8_t used_mask = 0;
  Resolution res;
  if (!prior.ok) {
    res.decision = ShotDecision::RejectedNoClassical;
  } else {
    res = resolve_channels(p, prior, used_mask);
  }

  double innovation = 0.0;
  if (res.decision == ShotDecision::Accepted) {
    // z = a_c - a_q observes b + s a (error-state measurement).
    const double z = prior.a_c_raw - res.a_q;
    const double r = res.var_q + prior.var_c;
    const double gate = cfg_.mode == Mode::QFusion ? cfg_.filter.innovation_gate_sigma : 0.0;
    const BiasFilter::Update u = filter_.update(z, res.a_q, r, gate);
    innovation = u.innovation;
    if (u.applied) {
      have_accepted_shot_ = true;
      last_accepted_t_ = p.trigger.t;
      last_fringe_ = res.n;
    } else {
      res.decision = ShotDecision::RejectedInnovation;
      used_mask = 0;
    }
  }
  ++counters_.shots[static_cast<int>(res.decision)];
  refresh_output_sigma();
  publish_shot(p, prior, res, used_mask, innovation);
  remember_closed(p.trigger.seq, false);
  p.used = false;
  --pending_count_;
}

void Engine::close_missing(PendingShot& p) {
  ++counters_.shots[static_cast<int>(ShotDecision::MissingReadout)];
  Resolution res;
  res.decision = ShotDecision::MissingReadout;
  publish_shot(p, Prior{}, res, 0, 0.0);
  remember_closed(p.trigger.seq, true);
  p.used = false;
  --pending_count_;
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

void Engine::remember_closed(std::uint32_t seq, bool timed_out) {
  closed_[static_cast<std::size_t>(closed_next_)] = ClosedShot{true, seq, timed_out};
  closed_next_ = (closed_next_ + 1) % kClosedMemory;
}

const Engine::ClosedShot* Engine::find_closed(std::uint32_t seq) const {
  for (const auto& c : closed_) {
    if (c.used && c.seq == seq) return &c;
  }
  return nullptr;
}

void Engine::refresh_output_sigma() {
  out_bias_ = filter_.bias();
  out_scale_ = filter_.scale_factor();
  out_inv_gain_ = 1.0 / (1.0 + out_scale_);
  out_bias_var_ = filter_.bias_variance();
  out_bias_var_rate_ = filter_.bias_variance_rate();
}

void Engine::restore_filter(const BiasFilter::Vec& x, const BiasFilter::Mat& P) {
  filter_.set_state(x, P);
  refresh_output_sigma();
}

// ------------------------------------------------------------- checkpoints

void Engine::snapshot(EngineSnapshot& s) const {
  s = EngineSnapshot{};
  s.identity = identity_of(cfg_);
  s.config_hash = identity_hash(s.identity);
  s.engine_t_ns = last_classical_t_ > last_trigger_t_ ? last_classical_t_ : last_trigger_t_;
  const BiasFilter::Vec& x = filter_.state();
  const BiasFilter::Mat& P = filter_.covariance();
  for (int i = 0; i < 3; ++i) {
    s.x[i] = x(i);
    for (int j = 0; j < 3; ++j) s.P[3 * i + j] = P(i, j);
  }
  s.filter_started = filter_started_ ? 1 : 0;
  s.filter_t_ns = filter_t_;
  s.have_accepted_shot = have_accepted_shot_ ? 1 : 0;
  s.last_accepted_t_ns = last_accepted_t_;
  s.last_fringe = last_fringe_;
  s.shots_accepted = counters_.shot_count(ShotDecision::Accepted);
  s.have_classical = have_classical_ ? 1 : 0;
  s.last_classical_t_ns = last_classical_t_;
  s.last_classical_seq = last_classical_seq_;
  s.last_classical_accel = last_classical_accel_;
  s.have_trigger = have_trigger_ ? 1 : 0;
  s.last_trigger_t_ns = last_trigger_t_;
  s.pending_shots = static_cast<std::uint8_t>(pending_count_);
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
  for (int i = 0; i < 3; ++i) {
    x(i) = s.x[i];
    for (int j = 0; j < 3; ++j) P(i, j) = s.P[3 * i + j];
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
