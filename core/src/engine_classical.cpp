// The engine's per-classical-sample path, in one translation unit so that
// its steps inline into on_classical (at 4 kHz each call's prologue and
// epilogue were ~15 of the ~400 instructions a sample): the stream checks,
// the conditioning (classical_checks.hpp), the ring and the smoother, and
// the fused output (paper eq 3.5 with the scale factor, its sigma and the
// navigation). Shots and their status are in engine.cpp and engine_output.cpp.
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/core/limits.hpp"

// The steps below are called from this file only. Inlining them changes no
// result (-ffp-contract=off everywhere, no excess precision on any target).
#define QFUSION_ALWAYS_INLINE [[gnu::always_inline]]

namespace qfusion::core {

QFUSION_ALWAYS_INLINE inline std::uint16_t Engine::check_stream(const hal::ClassicalSample& s) {
  std::uint16_t flags = 0;
  if (!have_classical_) return flags;
  const std::uint32_t missed = s.seq - last_classical_seq_ - 1u;  // wraps like the counter
  if (missed != 0u && missed < 0x80000000u) {
    counters_.classical_seq_gaps += missed;
    flags |= hal::fused_flags::kClassicalGap;
  }
  if (s.t - last_classical_t_ > max_gap_ns_) {
    ++counters_.classical_time_gaps;
    flags |= hal::fused_flags::kClassicalGap;
  }
  return flags;
}

QFUSION_ALWAYS_INLINE inline double Engine::condition_classical(const hal::ClassicalSample& s, std::uint16_t& flags, bool& valid) {
  double accel = s.accel;
  const ClassicalVerdict verdict = checks_.check(s, have_classical_, last_classical_accel_);
  switch (verdict) {
    case ClassicalVerdict::NonFinite:
    case ClassicalVerdict::OutOfRange:
      ++(verdict == ClassicalVerdict::NonFinite ? counters_.classical_held_nonfinite
                                                : counters_.classical_held_range);
      accel = last_classical_accel_;
      valid = false;
      flags |= hal::fused_flags::kHeld;
      break;
    case ClassicalVerdict::Clean: ++counters_.classical_accepted; break;
    case ClassicalVerdict::Step:
      ++counters_.classical_accepted;
      ++counters_.classical_steps;
      flags |= hal::fused_flags::kClassicalSuspect;
      // A level change faster than the platform can move is the sensor's:
      // it moves the bias by the step, known to about the initial sigma.
      if (cfg_.mode == Mode::QFusion) reacquire(accel - last_classical_accel_, s.t);
      break;
    case ClassicalVerdict::Spike:
      ++counters_.classical_held_spike;
      accel = last_classical_accel_;
      valid = false;
      flags |= hal::fused_flags::kHeld | hal::fused_flags::kClassicalSuspect;
      break;
    case ClassicalVerdict::Stuck:
      ++counters_.classical_held_stuck;  // the value is the last one anyway
      valid = false;                     // but it may not resolve a fringe
      flags |= hal::fused_flags::kClassicalSuspect;
      break;
  }
  if (s.status & hal::classical_status::kSaturated) {
    ++counters_.classical_saturated;
    valid = false;  // a clipped reading must not resolve a fringe
    flags |= hal::fused_flags::kClassicalSaturated;
  }
  checks_.settle(s, valid, verdict == ClassicalVerdict::Spike);
  return accel;
}

// First-order blend of the output bias towards the filter's: b_out moves by
// (1 - e^{-dt/tau}) of the gap at every sample. It starts at (and jumps to)
// the filter's bias until a shot is accepted, while the filter has not
// converged (its bias sigma above filter.converged_sigma: a start-up would
// carry the initial bias error for tau) and after every fringe
// re-acquisition: those corrections are information, not shot noise.
QFUSION_ALWAYS_INLINE inline double Engine::output_bias(hal::TimeNs t) {
  const bool converged = out_bias_var_ < converged_var_;
  if (!blend_started_ || !have_accepted_shot_ || !converged ||
      counters_.fringe_reacquisitions != blend_reacq_seen_) {
    blend_started_ = have_accepted_shot_;
    blend_reacq_seen_ = counters_.fringe_reacquisitions;
    blend_bias_ = out_bias_;
    blend_t_ = t;
    return blend_bias_;
  }
  const hal::TimeNs dt = t - blend_t_;
  if (dt != blend_dt_ns_) {
    // Jittered stamps change dt at every sample: below x = 1e-4 (5 ms
    // against T > 50 s) the series to x^4 is exact to rounding (the next
    // term is x^5 / 120 < 1e-18 x) and costs no exp.
    blend_dt_ns_ = dt;
    const double x = static_cast<double>(dt) * 1e-9 / cfg_.filter.output_bias_tau_s;
    blend_alpha_ = x < 1e-4 ? x * (1.0 - 0.5 * x * (1.0 - x / 3.0 * (1.0 - 0.25 * x))) : 1.0 - dm::exp(-x);
  }
  blend_bias_ += (out_bias_ - blend_bias_) * blend_alpha_;
  blend_t_ = t;
  return blend_bias_;
}

QFUSION_ALWAYS_INLINE inline void Engine::publish_fused(const hal::ClassicalSample& s, double accel, std::uint16_t flags) {
  hal::FusedOutput out;
  out.t = s.t;
  out.seq = s.seq;
  // Eq 3.5, a = a_c - b, divided by the scale factor's gain 1 + s.
  const double a_filter = (accel - out_bias_) * out_inv_gain_;
  // var(b) grows from the last update at the Gauss-Markov rate.
  double bias_var = out_bias_var_;
  if (filter_started_ && s.t > filter_t_) {
    bias_var += out_bias_var_rate_ * static_cast<double>(s.t - filter_t_) * 1e-9;
  }
  const double nav_bias_var = bias_var;  // the navigation integrates the filter's bias
  // Qfusion mode only: the paper's eq 3.5 applies b as it is.
  if (blend_output_) {
    const double b = output_bias(s.t);
    out.accel = (accel - b) * out_inv_gain_;
    // The blend's lag d = b_filter - b_out is known; the filter's error is
    // orthogonal to everything it has seen, d included, so the output
    // bias's mean square error is var(b) + d^2.
    const double d = out_bias_ - b;
    bias_var += d * d;
    out.bias = b;
  } else {
    out.accel = a_filter;
    out.bias = out_bias_;
  }
  out.accel_sigma = dm::sqrt((bias_var + classical_var_) * out_inv_gain_ * out_inv_gain_);
  out.scale_factor = out_scale_;
  // The navigation integrates the filter's bias: a step in b is a kink in
  // velocity, not noise there, and a lagged bias would integrate into it.
  const bool nav_was_started = nav_.started();
  const hal::TimeNs nav_t0 = nav_.last_t();
  nav_.step(s.t, a_filter);
  // Its sigma only for a navigation output (~35 instructions a sample).
  if (nav_sigma_on_ && nav_was_started) {
    const double g2 = out_inv_gain_ * out_inv_gain_;
    nav_sigma_.step(static_cast<double>(s.t - nav_t0) * 1e-9, dm::sqrt(nav_bias_var * g2), classical_var_ * g2);
  }
  if (nav_reset_pending_) {
    nav_.reset_position();
    nav_sigma_.reset_position();
    nav_reset_pending_ = false;
    ++nav_resets_;
  }
  out.velocity = nav_.velocity();
  out.position = nav_.position();
  out.fringe = last_fringe_;
  if (bias_var < converged_var_) {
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

QFUSION_ALWAYS_INLINE inline void Engine::classical_step(const hal::ClassicalSample& s) {
  if (!configured_) {
    ++counters_.events_unconfigured;
    return;
  }
  ++counters_.classical_received;
  if (!time_in_range(s.t) || (have_classical_ && s.t <= last_classical_t_)) {
    ++counters_.classical_dropped_time;  // no valid place in time: drop
    return;
  }
  std::uint16_t flags = check_stream(s);
  // The stamps' jitter enters qfusion's prior only (paper mode: eq 3.3's raw a_c).
  if (qfusion_mode_ && have_classical_ && flags == 0) classical_jitter_.add(s.t - last_classical_t_);
  bool valid = true;
  const double accel = condition_classical(s, flags, valid);
  have_classical_ = true;
  last_classical_t_ = s.t;
  last_classical_seq_ = s.seq;
  last_classical_accel_ = accel;
  BufferedSample& b = ring_.push_slot();
  b.t = s.t;
  b.accel = accel;
  b.valid = valid;
  if (smooth_window_) {
    smoother_.forward(b);
    if (learn_dynamics_) dynamics_.add(b);
  } else {
    b.fwd_epoch = 0;
    b.fwd_n = 0;
    b.fwd_a = 0.0;
    b.fwd_j = 0.0;
    b.fwd_nis = 0.0;
  }
  // A shot whose window this sample closes is resolved first, so this output
  // already carries the new bias.
  if (shots_.pending_count() > 0) service_pending(s.t);
  publish_fused(s, accel, flags);
}

void Engine::on_classical(const hal::ClassicalSample& s) { classical_step(s); }

// Every input; a classical sample (most of them) runs inline here.
QFUSION_ALWAYS_INLINE inline void Engine::event_step(const hal::InputEvent& ev) {
  switch (ev.kind) {
    case hal::InputEvent::Kind::Classical: classical_step(ev.classical); break;
    case hal::InputEvent::Kind::Trigger: on_trigger(ev.trigger); break;
    case hal::InputEvent::Kind::Readout: on_readout(ev.readout); break;
  }
}

void Engine::on_event(const hal::InputEvent& ev) { event_step(ev); }

void Engine::on_events(const hal::InputEvent* events, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) event_step(events[i]);
}

}  // namespace qfusion::core
