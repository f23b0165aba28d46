// The window acceleration from every classical sample that carries
// information about it (docs/method.md, "The smoothed window prediction").
//
// Locally the platform's acceleration is modelled as an integrated random
// walk: state [a, j], j' white with spectral density q [(m/s^3)^2/s], the
// samples y_k = a(t_k) + w_k with var(w) = sigma_c^2 (the classical bias is
// constant over the span and lands in a, which is what the shot's
// z = a_c - a_q wants). For this model the minimum-variance estimate of a at
// the window's centre is a two-filter smoother:
//   forward   a steady-state Kalman filter run on every sample (O(1): its
//             state is stored with the sample in the ring);
//   backward  an information filter over the span_s after the centre, from
//             a diffuse start; for the nominal sample spacing its gains are a
//             fixed table, so at shot time it is a dot product.
// Both are combined in information form at the centre. The estimate is
// honest while the model holds; the forward innovations around the window
// are checked against their predicted variance (a chi-square test), and the
// engine falls back to the interpolating prediction (classical_window.hpp)
// when they fail, when the ring is not continuous over the span, or when
// q is not known yet (dynamics_estimate.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "qfusion/core/classical_window.hpp"

namespace qfusion::core {

struct SmoothedWindow {
  bool ok = false;
  double accel = 0.0;         // estimate of the window-weighted acceleration
  double var = 0.0;           // its error variance under the model [(m/s^2)^2]
  double white_factor = 0.0;  // var / sigma_c^2: the counterpart of sum w^2
};

// The forward filter after the newest sample (checkpointed).
struct SmootherForward {
  std::uint8_t have = 0;  // a sample has been seen (its time is t_ns)
  std::int64_t t_ns = 0;
  std::uint32_t n = 0;    // samples since the filter restarted (0: not running)
  double a = 0.0, j = 0.0;
  double nis = 0.0;       // running sum of the normalised squared innovations
};

class WindowSmoother {
 public:
  // Most backward samples the table holds: 0.128 s at 4 kHz.
  static constexpr std::size_t kMaxSpan = 512;
  // Chi-square test on the forward innovations of the 2 n samples around
  // the window: mean + 4 standard deviations (p ~ 1e-3 for n >= 8).
  static constexpr double kNisSigmas = 4.0;

  // rate_hz, sigma_c^2 of a sample, the backward span [s], T [s], the
  // largest gap the forward filter runs across [s].
  void configure(double rate_hz, double white_var, double span_s, double half_interrogation_s,
                 double max_gap_s);
  // Recomputes the gains for q (no-op when unchanged). Bounded work: the
  // Riccati iteration stops at kMaxRiccati steps.
  void set_q(double q);
  double q() const { return q_; }
  bool has_q() const { return q_ > 0.0; }
  // Samples the backward pass needs after the window's centre.
  std::size_t span_samples() const { return span_; }

  // Runs the forward filter onto s (s.fwd_*), on from the previous sample.
  // An invalid sample, a gap or new gains restart it.
  void forward(BufferedSample& s);
  const SmootherForward& forward_state() const { return fwd_; }
  void set_forward_state(const SmootherForward& f) { fwd_ = f; }

  // The smoothed acceleration at t_mid (on the samples' time base), or not
  // ok (see the class comment).
  SmoothedWindow predict(const ClassicalRing& ring, hal::TimeNs t_mid) const;

 private:
  void steady_state_forward();
  void backward_table();

  double h_ = 0.0;          // nominal sample period [s]
  double r_ = 0.0;          // sigma_c^2
  double T_ = 0.0;          // half interrogation time
  hal::TimeNs max_gap_ns_ = 0;
  hal::TimeNs period_ns_ = 0;
  double q_ = 0.0;
  std::size_t span_ = 0;
  // Forward steady state: gains, posterior covariance, innovation variance.
  double k0_ = 0.0, k1_ = 0.0;
  double p00_ = 0.0, p01_ = 0.0, p11_ = 0.0;
  double inv_s_ = 0.0;
  std::uint32_t n_conv_ = 0;
  std::uint16_t epoch_ = 0;  // bumped with every change of gains (in the ring's samples)
  SmootherForward fwd_{};  // samples after a restart until the transient is gone
  // Backward: information at the first sample after the centre, and the
  // weight of each later sample in the information vector.
  double y00_ = 0.0, y01_ = 0.0, y11_ = 0.0;
  std::array<double, kMaxSpan> u0_{}, u1_{};
};

// Per sample: defined here so the engine inlines it.
inline void WindowSmoother::forward(BufferedSample& s) {
  const bool restart = fwd_.n == 0 || fwd_.have == 0 || s.t - fwd_.t_ns > max_gap_ns_;
  const double dt = static_cast<double>(s.t - fwd_.t_ns) * 1e-9;  // ns to s
  fwd_.have = 1;
  fwd_.t_ns = s.t;
  if (!has_q() || !s.valid || restart) {
    fwd_.n = has_q() && s.valid ? 1u : 0u;
    fwd_.a = s.accel;
    fwd_.j = 0.0;
  } else {
    const double a_pred = fwd_.a + fwd_.j * dt;
    const double e = s.accel - a_pred;
    fwd_.a = a_pred + k0_ * e;
    fwd_.j += k1_ * e;
    fwd_.nis += e * e * inv_s_;
    if (fwd_.n < 0xffffffffu) ++fwd_.n;
  }
  s.fwd_epoch = epoch_;
  s.fwd_n = fwd_.n;
  s.fwd_a = fwd_.a;
  s.fwd_j = fwd_.j;
  s.fwd_nis = fwd_.nis;
}

}  // namespace qfusion::core
