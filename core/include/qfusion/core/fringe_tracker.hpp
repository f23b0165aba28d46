// Online estimate of one channel's fringe offset O and contrast C
// (S/N = O + C sin(phi), atom_model.hpp) from its shots.
//
// The prior predicts a shot's phase phi = k_eff T^2 a_prior + phi0 to
// k_eff T^2 sigma_prior, whatever its fringe number (sin does not care), so
// the signal is a linear measurement of [O, C]:
//   y = O + C E[sin(phi + e)] + noise,  E[sin(phi + e)] = sin(phi) e^{-v/2}
// for e ~ N(0, v), with R = C^2 var(sin(phi + e)) + the signal's own noise.
// The state is [O, C, dO/dt, dC/dt]: a fringe that drifts (a cloud that
// warms, a laser that fades) drifts smoothly, and a rate state follows a
// ramp without lag at a small steady-state sigma, where a random walk fast
// enough to follow it would cost every shot's a_q variance (docs/method.md).
// The covariance enters the resolver's measurement variance
// (fringe_resolver.hpp), so a fringe the engine knows only roughly widens
// a_q instead of biasing it. Shots whose prior phase is vaguer than
// max_phase_sigma teach nothing and are skipped; innovations beyond 5 sigma
// are refused (a wrong prior) and counted by the engine. A fringe that
// jumped (after an outage, a step in the optics) refuses every shot: after
// kReinflateAfter refusals in a row the level variances grow by 0.02^2,
// as the bias filter's do on a re-acquisition.
#pragma once

#include <Eigen/Core>

#include "qfusion/core/config.hpp"

namespace qfusion::core {

enum class FringeUpdate : unsigned char { Applied, Skipped, Outlier };

class FringeTracker {
 public:
  static constexpr int kStates = 4;  // O, C, dO/dt, dC/dt
  static constexpr int kReinflateAfter = 5;
  using Vec = Eigen::Matrix<double, kStates, 1>;
  using Mat = Eigen::Matrix<double, kStates, kStates>;

  FringeTracker() { x_.setZero(); P_.setZero(); }
  FringeTracker(const AtomConfig& atom, const FringeTrackConfig& cfg);

  // One shot at t_s [s]: signal y, the prior phase and its variance [rad^2],
  // the signal's own noise variance.
  FringeUpdate update(double t_s, double signal, double phase, double phase_var, double signal_var);

  double offset() const { return x_(0); }
  double contrast() const { return x_(1); }
  double var_offset() const { return P_(0, 0); }
  double var_contrast() const { return P_(1, 1); }
  double cov() const { return P_(0, 1); }

  const Vec& state() const { return x_; }
  const Mat& covariance() const { return P_; }
  void set_state(const Vec& x, const Mat& P) { x_ = x; P_ = P; }

  // Checkpoints (checkpoint.hpp): the time base of the last update, and the
  // prediction alone (the one an update makes over its gap, used over an
  // outage).
  bool started() const { return started_; }
  double last_t_s() const { return t_s_; }
  void set_time(bool started, double t_s) { started_ = started; t_s_ = t_s; }
  // Outliers in a row so far (a run of kReinflateAfter re-inflates).
  int outlier_run() const { return outlier_run_; }
  void set_outlier_run(int n) { outlier_run_ = n; }
  void predict(double dt_s);

 private:
  FringeTrackConfig cfg_{};
  Vec x_;
  Mat P_;
  bool started_ = false;
  double t_s_ = 0.0;
  int outlier_run_ = 0;
};

}  // namespace qfusion::core
