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
  jump_span_ns_ = to_ns(static_cast<double>(kStepConfirm + 2) / cfg_.classical.rate_hz);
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
  bool spike_held = false;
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
    const Suspect suspect = classify_classical(s);
    spike_held = suspect == Suspect::Spike;
    switch (suspect) {
      case Suspect::None: ++counters_.classical_accepted; break;
      case Suspect::Step:
        ++counters_.classical_accepted;
        ++counters_.classical_steps;
        flags |= hal::fused_flags::kClassicalSuspect;
        // A level change faster than the platform can move is the sensor's:
        // it moves the bias by the step, known to about the initial sigma.
        if (cfg_.mode == Mode::QFusion) {
          filter_.reinflate(accel - last_classical_accel_);
          ++counters_.fringe_reacquisitions;
          reacquiring_ = true;
          refresh_output_sigma();
        }
        break;
      case Suspect::Spike:
        ++counters_.classical_held_spike;
        accel = last_classical_accel_;
        valid = false;
        flags |= hal::fused_flags::kHeld | hal::fused_flags::kClassicalSuspect;
        break;
      case Suspect::Stuck:
        ++counters_.classical_held_stuck;  // the value is the last one anyway
        valid = false;                     // but it may not resolve a fringe
        flags |= hal::fused_flags::kClassicalSuspect;
        break;
    }
  }
  last_raw_accel_ = s.accel;
  if (s.status & hal::classical_status::kSaturated) {
    ++counters_.classical_saturated;
    valid = false;  // a clipped reading must not resolve a fringe
    flags |= hal::fused_flags::kClassicalSaturated;
  }
  // The jump test compares with the last clean reading (a held spike keeps it).
  jump_ref_ok_ = valid || spike_held;
  if (valid) {
    jump_ref_t_ = s.t;
    jump_ref_seq_ = s.seq;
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
  if (reacquiring_) flags |= hal::fused_flags::kReacquiring;
  out.flags = flags;
  sink_.on_fused(out);
}

Engine::Suspect Engine::classify_classical(const hal::ClassicalSample& s) {
  // A clipped reading is flagged as such (below); its level says nothing.
  if (!have_classical_ || (s.status & hal::classical_status::kSaturated)) {
    jump_run_ = 0;
    same_run_ = 0;
    return Suspect::None;
  }
  const int stuck_n = cfg_.classical.stuck_samples;
  if (stuck_n > 0) {
    same_run_ = s.accel == last_raw_accel_ ? same_run_ + 1 : 0;
    if (same_run_ + 1 >= stuck_n) return Suspect::Stuck;
  }
  const double mj = cfg_.classical.max_jump;
  // Long after the last clean reading, or after one that was not clean
  // (saturated, stuck, held), the signal may have moved anywhere: no jump
  // test. Within a few sample periods (by time stamp and by sample counter:
  // either may lie) it cannot move by max_jump.
  const std::uint32_t since = s.seq - jump_ref_seq_;
  if (!(mj > 0.0) || !jump_ref_ok_ || s.t - jump_ref_t_ > jump_span_ns_ ||
      since > static_cast<std::uint32_t>(kStepConfirm + 2)) {
    jump_run_ = 0;
    return Suspect::None;
  }
  if (!(abs_d(s.accel - last_classical_accel_) > mj)) {
    jump_run_ = 0;
    return Suspect::None;
  }
  // Away from the last good level: a spike, unless it holds (a step).
  jump_run_ = jump_run_ > 0 && abs_d(s.accel - jump_level_) <= mj ? jump_run_ + 1 : 1;
  jump_level_ = s.accel;
  if (jump_run_ < kStepConfirm) return Suspect::Spike;
  jump_run_ = 0;
  return Suspect::Step;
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
  // A signal beyond the fringe (|S - offset| > C by more than 5 sigma of the
  // signal noise) cannot come from the model: a wrong offset or contrast.
  const AtomModel& m = models_[ch];
  const double n_atoms = rd.atoms > 0.0 ? rd.atoms : cfg_.atom.atoms_nominal;
  const double sig_noise = cfg_.quantum.model == QuantumNoise::Detection ? cfg_.quantum.detection_sigma
                                                                           : 1.0 / dm::sqrt(n_atoms);
  const double beyond = abs_d(rd.signal - m.offset()) - m.contrast();
  if (!dm::is_finite(rd.signal) || !dm::is_finite(rd.atoms) || !atoms_ok || abs_d(rd.signal) > 1.5 ||
      beyond > 5.0 * sig_noise) {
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
  // Two or more refusals in a row: the prior is suspect, so a shot that
  // happens to fit it is not trusted either, until the search re-acquires or
  // kVindicate shots in a row fit it (the refusals were noise after all).
  bool suspect = res.decision == ShotDecision::Accepted && cfg_.mode == Mode::QFusion &&
                 cfg_.resolver.reacquire_after > 0 && refusal_streak_ >= 2 && !reacquiring_;
  if (suspect && ++suspect_fits_ >= kVindicate) {
    suspect = false;
    refusal_streak_ = 0;
  }
  if (suspect) {
    res.decision = ShotDecision::RejectedResidual;
    used_mask = 0;
    ++counters_.shots_suspect_prior;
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
  if (!suspect) track_refusals(p, prior, res);
  refresh_output_sigma();
  publish_shot(p, prior, res, used_mask, innovation);
  remember_closed(p.trigger.seq, false);
  p.used = false;
  --pending_count_;
}

void Engine::track_refusals(const PendingShot& p, const Prior& prior, const Resolution& res) {
  if (res.decision == ShotDecision::Accepted) {
    refusal_streak_ = 0;
    suspect_fits_ = 0;
    reacquiring_ = false;
    return;
  }
  const int k = cfg_.resolver.reacquire_after;
  if (k <= 0 || cfg_.mode != Mode::QFusion || !prior.ok) return;
  if (res.decision != ShotDecision::RejectedResidual && res.decision != ShotDecision::RejectedInnovation) return;
  suspect_fits_ = 0;
  // The channel on the steepest part of its fringe stands for the shot.
  int ch = -1;
  double best_x = 2.0;
  for (int c = 0; c < cfg_.atom.channels; ++c) {
    if (!(p.readout_mask & (1u << c))) continue;
    const double x = abs_d(models_[c].normalised(p.readouts[c].signal));
    if (ch < 0 || x < best_x) {
      ch = c;
      best_x = x;
    }
  }
  if (ch < 0) return;
  RefusedShot& r = streak_[static_cast<std::size_t>(refusal_streak_)];
  r.a_c_raw = prior.a_c_raw;
  r.var_c = prior.var_c;
  r.signal = p.readouts[ch].signal;
  r.atoms = p.readouts[ch].atoms;
  r.channel = ch;
  if (++refusal_streak_ < k) return;
  double bias = 0.0;
  if (!search_bias(bias)) {
    // No unique fit yet: slide the window (drop the oldest) and keep looking.
    for (int i = 1; i < k; ++i) streak_[static_cast<std::size_t>(i - 1)] = streak_[static_cast<std::size_t>(i)];
    refusal_streak_ = k - 1;
    return;
  }
  refusal_streak_ = 0;
  filter_.reinflate(bias - filter_.bias());
  ++counters_.fringe_reacquisitions;
  reacquiring_ = true;
}

bool Engine::search_bias(double& bias_out) const {
  // Hypotheses: the bias under which the first refused shot sits exactly on
  // one of its candidates; each is scored by how well the others fit any of
  // theirs (chi^2 of the nearest-candidate distances).
  const double g = 1.0 + filter_.scale_factor();
  const double b0 = filter_.bias();
  const double range = cfg_.resolver.reacquire_range;
  const RefusedShot& s0 = streak_[0];
  const AtomModel& m0 = models_[s0.channel];
  const double th0 = m0.theta(s0.signal);
  const auto width = static_cast<std::int32_t>(range / m0.fringe_period()) + 2;
  double best = 1e300, second = 1e300, best_b = b0;
  for (int br = 1; br >= -1; br -= 2) {
    const auto nc = static_cast<std::int32_t>(dm::round_half_away(m0.fringe_float((s0.a_c_raw - b0) / g, th0, br)));
    for (std::int32_t n = nc - width; n <= nc + width; ++n) {
      const double b = s0.a_c_raw - g * m0.accel(th0, br, n);
      if (!(abs_d(b - b0) <= range)) continue;
      double chi2 = 0.0;
      for (int k = 1; k < refusal_streak_; ++k) {
        const RefusedShot& s = streak_[static_cast<std::size_t>(k)];
        const AtomModel& m = models_[s.channel];
        const double a = (s.a_c_raw - b) / g;
        const double th = m.theta(s.signal);
        double d_min = 1e300;
        for (int bk = 1; bk >= -1; bk -= 2) {
          const auto nk = static_cast<std::int32_t>(dm::round_half_away(m.fringe_float(a, th, bk)));
          for (std::int32_t dn = -1; dn <= 1; ++dn) {
            const double d = abs_d(m.accel(th, bk, nk + dn) - a);
            if (d < d_min) d_min = d;
          }
        }
        const double var = s.var_c / (g * g) + resolvers_[s.channel].measurement_variance(s.signal, s.atoms);
        chi2 += d_min * d_min / var;
      }
      if (chi2 < best) {
        second = best;
        best = chi2;
        best_b = b;
      } else if (chi2 < second) {
        second = chi2;
      }
    }
  }
  // A fit within ~2 sigma per shot, and the runner-up less likely by the
  // resolver's own bound: exp(-(second - best) / 2) <= max_p_wrong.
  const double shots = static_cast<double>(refusal_streak_ - 1);
  const double margin = -2.0 * dm::log(cfg_.resolver.max_p_wrong);
  if (!(best <= 4.0 * shots) || !(second - best >= margin)) return false;
  bias_out = best_b;
  return true;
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
