// Truth specific-force profiles of the simulated scenario.
//
// A profile owns the true state of the vehicle along its 1D track: specific
// force a, its rate da/dt ("jerk"), velocity v and position p, starting with
// v = p = 0 at the profile's start time. It only moves forward: advance()
// takes a non-decreasing list of times and writes the state at each, so a
// caller asks for a whole block of instants (the classical sample times and
// the atom-window nodes, merged) with one virtual call, and the per-sample
// hot path has no virtual dispatch.
//
// v and p are integrated with the two-point Hermite (cubic) rule from a and
// da/dt at both ends of each step:
//   v1 = v0 + h (a0 + a1)/2 + h^2 (j0 - j1)/12
//   p1 = p0 + h v0 + h^2 (7 a0 + 3 a1)/20 + h^3 (3 j0 - 2 j1)/60
// which is exact for a cubic a(t) (the trapezoid rule of the navigation is
// exact only for a linear one). See docs/simulation.md for its error on the
// Gauss-Markov profile.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "qfusion/hal/events.hpp"
#include "qfusion/sim/anti_alias.hpp"
#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

struct TruthPoint {
  hal::TimeNs t = 0;
  double a = 0.0;     // specific force [m/s^2]
  double jerk = 0.0;  // da/dt [m/s^3]
  double v = 0.0;     // velocity [m/s]
  double p = 0.0;     // position [m]
  // What a classical sensor with an anti-aliasing filter sees at t (its
  // filter's output): filled only after set_sensor_filter(); else unset.
  double a_sensed = 0.0;
};

class TruthProfile {
 public:
  virtual ~TruthProfile() = default;

  // Advances through times[i] (non-decreasing and not before state().t) and
  // writes the state at each into out[i]; out.size() >= times.size().
  // Throws std::invalid_argument for a time before the current state.
  virtual void advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) = 0;

  // The current state (the last time advanced to, or the start).
  virtual TruthPoint state() const = 0;

  // From now on advance() also fills TruthPoint::a_sensed: the truth through
  // the classical sensor's anti-aliasing filter (anti_alias.hpp). A profile
  // passes its sinusoids through the exact gain H(f) and delays the rest by
  // the filter's group delay; its base profile gets the same call.
  virtual void set_sensor_filter(const AntiAliasFilter& f) = 0;

  // One time (convenience; one virtual call per point).
  TruthPoint advance_to(hal::TimeNs t) {
    TruthPoint p{};
    advance(std::span<const hal::TimeNs>(&t, 1), std::span<TruthPoint>(&p, 1));
    return p;
  }
};

// Two-point Hermite step of v and p (the rule above), h in seconds.
inline void hermite_step(TruthPoint& s, double h, double a1, double j1) {
  const double a0 = s.a;
  const double j0 = s.jerk;
  const double h2 = h * h;
  s.p += h * s.v + h2 * (7.0 * a0 + 3.0 * a1) / 20.0 + h2 * h * (3.0 * j0 - 2.0 * j1) / 60.0;
  s.v += h * (a0 + a1) / 2.0 + h2 * (j0 - j1) / 12.0;
  s.a = a1;
  s.jerk = j1;
}

inline double ns_to_s(hal::TimeNs dt) { return static_cast<double>(dt) * 1e-9; }

// ---------------------------------------------------------------------------
// The paper's random specific force, band-limited.
//
// a is the output of two real poles at -omega (omega = 2 pi f_c) driven by
// white jerk noise of intensity q (critically damped second order):
//   d/dt [a, j] = [[0, 1], [-omega^2, -2 omega]] [a, j] + [0, 1] w,  E[w w'] = q delta.
// Two-sided PSD S_a(f) = q / (omega^2 + (2 pi f)^2)^2, so var(a) = q/(4 omega^3)
// and q = 4 omega^3 sigma_a^2; var(j) = omega^2 sigma_a^2, cov(a, j) = 0.
// The state starts from this stationary distribution and is propagated by the
// exact discretisation for any step h: x1 = Phi(h) x0 + L(h) z, z ~ N(0, I),
// with L the Cholesky factor of the exact Qd(h).
struct GaussMarkovTruthConfig {
  double sigma_a = 1.0;    // stationary sigma of a [m/s^2]
  double corner_hz = 0.1;  // f_c: both poles at 2 pi f_c [Hz]
};

// Exact transition over h for the model above.
struct Gm2Step {
  double phi[2][2] = {{1.0, 0.0}, {0.0, 1.0}};
  double q[2][2] = {{0.0, 0.0}, {0.0, 0.0}};  // Qd
  double l11 = 0.0, l21 = 0.0, l22 = 0.0;     // Cholesky of Qd
};
Gm2Step gm2_discretise(double omega, double q, double h);

// I_k = int_0^h s^k e^{-beta s} ds for k = 0, 1, 2, cancellation-free for all
// beta h >= 0 (series below beta h = 1, closed form above). Exposed for tests.
std::array<double, 3> exp_moments(double beta, double h);

class GaussMarkovTruth final : public TruthProfile {
 public:
  // Stationary start at t0 with v = p = 0; nominal_step_ns is the step whose
  // transition is computed once up front (the classical sample period).
  GaussMarkovTruth(const GaussMarkovTruthConfig& cfg, hal::TimeNs t0, std::uint64_t seed,
                   hal::TimeNs nominal_step_ns = 5'000'000);

  void advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) override;
  TruthPoint state() const override { return s_; }
  // The slow process delayed by tau_g to first order: a(t - tau) ~ a - tau da/dt
  // (error sqrt(q tau^3 / 3): 1.7e-4 sigma_a at tau = 4.5 ms; docs/simulation.md).
  void set_sensor_filter(const AntiAliasFilter& f) override {
    sensed_ = f.on();
    delay_s_ = f.group_delay_s();
  }

  // Non-virtual single step for callers that hold the concrete type.
  const TruthPoint& step_to(hal::TimeNs t);

  // Replaces (a, da/dt) (deterministic starts in tests); v and p are kept.
  void set_state(double a, double jerk) {
    s_.a = a;
    s_.jerk = jerk;
  }

  double omega() const { return omega_; }
  double q() const { return q_; }
  const GaussMarkovTruthConfig& config() const { return cfg_; }

 private:
  const Gm2Step& step_for(hal::TimeNs dt);

  struct CacheEntry {
    hal::TimeNs dt = -1;
    Gm2Step step{};
  };
  // The nominal step with the Hermite rule's coefficients multiplied out
  // (no divisions on the per-sample path).
  struct NominalStep {
    hal::TimeNs dt = -1;
    double p00 = 1.0, p01 = 0.0, p10 = 0.0, p11 = 1.0;  // Phi
    double l11 = 0.0, l21 = 0.0, l22 = 0.0;             // Cholesky of Qd
    double h = 0.0, h_2 = 0.0, h2_12 = 0.0;             // h, h/2, h^2/12
    double pa0 = 0.0, pa1 = 0.0, pj0 = 0.0, pj1 = 0.0;  // 7h^2/20, 3h^2/20, h^3/20, -h^3/30
  };
  static constexpr std::size_t kZ = 512;  // deviates drawn per batch (two per step)
  static void nominal_step(const NominalStep& n, TruthPoint& st, double z1, double z2);
  void step_nominal(double z1, double z2);
  void step_with(hal::TimeNs dt, double z1, double z2);
  void refill();

  GaussMarkovTruthConfig cfg_{};
  double omega_ = 0.0;
  double q_ = 0.0;
  TruthPoint s_{};
  Xoshiro256pp rng_;
  // Slot 0 holds the nominal step; the others the last few odd steps (the
  // atom-window sub-steps and the pieces around them recur every shot).
  std::array<CacheEntry, 4> cache_{};
  std::size_t cache_next_ = 1;
  NominalStep nom_{};
  double z_[kZ] = {};  // deviates drawn ahead, consumed in order from zpos_
  std::size_t zpos_ = 0;
  std::size_t zlen_ = 0;
  bool sensed_ = false;
  double delay_s_ = 0.0;
};

// ---------------------------------------------------------------------------
// A deterministic sinusoid a(t) = offset + amplitude sin(2 pi f (t - t0) + phase),
// integrated with the same Hermite rule (its analytic v and p test that rule;
// later profiles add vibration on top of it).
struct SineTruthConfig {
  double offset = 0.0;
  double amplitude = 1.0;
  double frequency_hz = 0.1;
  double phase_rad = 0.0;
};

class SineTruth final : public TruthProfile {
 public:
  SineTruth(const SineTruthConfig& cfg, hal::TimeNs t0);

  void advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) override;
  TruthPoint state() const override { return s_; }
  // The offset as it is, the sinusoid through H(f).
  void set_sensor_filter(const AntiAliasFilter& f) override {
    sensed_ = f.on();
    gain_ = f.gain(cfg_.frequency_hz);
  }

  // Analytic a, v, p at t (v(t0) = p(t0) = 0).
  TruthPoint exact(hal::TimeNs t) const;

 private:
  bool sensed_ = false;
  AntiAliasGain gain_{};
  SineTruthConfig cfg_{};
  hal::TimeNs t0_ = 0;
  TruthPoint s_{};
};

// ---------------------------------------------------------------------------
// Sensitivity-weighted average over an atom shot window [t0, t0 + 2T]:
//   a_eff = (1/T^2) int_0^{2T} g(tau) a(t0 + tau) dtau,
//   g = tau on [0, T], 2T - tau on [T, 2T],
// by composite Simpson on M equal sub-intervals (M a multiple of 4, so the
// kink of g at T falls on a panel boundary and g itself is integrated exactly).
class WindowQuadrature {
 public:
  static constexpr int kMaxSubsteps = 64;

  WindowQuadrature() = default;
  WindowQuadrature(hal::TimeNs two_T_ns, int substeps);

  int substeps() const { return m_; }
  int nodes() const { return m_ + 1; }
  // Offset of node j from the window start (integer ns, rounded down).
  hal::TimeNs node_offset(int j) const { return (two_T_ns_ * j) / m_; }
  // Weight of a(t0 + tau_j) in a_eff (they sum to 1).
  double weight(int j) const { return w_[static_cast<std::size_t>(j)]; }

 private:
  hal::TimeNs two_T_ns_ = 2'000'000;
  int m_ = 8;
  std::array<double, kMaxSubsteps + 1> w_{};
};

// a_eff of one window, advancing the profile through the window's nodes.
double window_average(TruthProfile& truth, const WindowQuadrature& quad, hal::TimeNs t0);

}  // namespace qfusion::sim
