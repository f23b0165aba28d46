// The consistency propagator of the Monte Carlo campaigns: the velocity,
// position and bias sigmas the filter's model implies, to compare with the
// errors the runs measure (campaign.cpp fills them per run, the JSON and CSV
// carry them as *_pred, docs/montecarlo-schema.md).
//
// An independent check, on purpose. It re-derives the filter's Gauss-Markov
// model here, with its own 4x4 matrix code, and shares nothing with the
// filter's code (core/bias_filter: no header, no function, no Eigen type): a
// mistake in the filter's discretisation, its Joseph update or its priors
// then shows up as a gap between the runs' RMS and these sigmas instead of
// being copied into both. What it does share is the engine's configuration
// (the model's parameters, EngineConfig) and the engine's decisions (which
// shots were accepted, with the sigmas the engine reported for them), plus
// the deterministic math (core::dm) and the classical model's
// one_minus_exp_neg, so its bits are the same on every architecture.
//
// The filter reports var(b_hat) and FusedOutput::accel_sigma, but no
// velocity or position sigma, because its state has no navigation error.
// The propagator is a covariance-only model of the error state
// x = [e_p, e_v, db_c, db_gm] (navigation errors and the filter's bias
// errors) driven by the engine's own decisions:
//   dx/dt = [e_v, db_c + db_gm + w, 0, -db_gm / tau + eta],
//   w white with density sigma_c^2 dt (the trapezoid of white samples),
//   eta white with density 2 sigma_gm^2 / tau (the filter's Gauss-Markov model),
// propagated exactly between events; at every accepted shot (at the window
// centre, where the filter updates) the engine's gain on the bias states,
// K = P_b H^T / S with H = [0, 0, 1, 1] and S = H P H^T + R, is applied in
// Joseph form with the engine's R (recovered from the shot status:
// R = a_quantum_sigma^2 + var_c, var_c = a_prior_sigma^2 in paper mode and
// a_prior_sigma^2 (1 + s)^2 - H P H^T in qfusion mode). The navigation
// errors are not corrected by an update (the engine does not reset its
// navigation), so their covariance is what the filter's gains imply. It
// starts from P_b = the filter's initial covariance, e_v = e_p = 0. The
// scale-factor state is not modelled (its runs are approximate).
//
// With filter.output_bias_tau_s = T > 0 the output's bias b_out follows the
// filter's through a first-order blend (core engine_output.cpp) and the
// navigation keeps the filter's bias, so only the bias prediction changes:
// b_out - b = (b_hat - b) - d with the lag d = b_hat - b_out orthogonal to
// the filter's error, var = H P H^T + V_d. V_d decays as e^{-2h/T} between
// shots and grows at every accepted shot by the variance of its correction,
// (H P H^T)^2 / S; it is 0 at the first accepted shot (the output starts
// at the filter's bias).
#pragma once

#include <array>
#include <cstddef>

#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::sim {

// The predicted fields, per time bin (CampaignResult::rms_pred).
enum PredField : int { kPredVelocity = 0, kPredPosition = 1, kPredBias = 2, kPredFields = 3 };

class CovariancePropagator {
 public:
  using Mat = double[4][4];  // x = [e_p, e_v, db_c, db_gm]

  explicit CovariancePropagator(const core::EngineConfig& ec);

  // P to the filter's initial covariance, time 0 (the run start).
  void reset();
  // To time t (ns from the run start), then the engine's update for an
  // accepted shot with the status sigmas.
  void update_at(hal::TimeNs t_ns, const hal::ShotStatus& st);
  // Variances of [e_v, e_p, bias] at t_ns (>= the last update), from a copy.
  void sigmas_sq_at(hal::TimeNs t_ns, double out[kPredFields]);

  // lag_var: V_d at t_ns (0 without the output blend).
  void set_state(hal::TimeNs t_ns, const Mat& P, double lag_var = 0.0);
  const Mat& P() const { return P_; }
  double lag_var() const { return lag_var_; }
  hal::TimeNs time_ns() const { return t_ns_; }

 private:
  struct Step {
    hal::TimeNs h = -1;
    Mat phi{};
    Mat q{};
  };

  void propagate(Mat& P, hal::TimeNs h_ns);
  const Step& step(hal::TimeNs h_ns);

  double beta_ = 0.0, qw_ = 0.0, qeta_ = 0.0, p0c_ = 0.0, p0g_ = 0.0;
  bool paper_ = false;
  double out_tau_s_ = 0.0;  // filter.output_bias_tau_s
  bool updated_ = false;    // an accepted shot has been applied since reset()
  double lag_var_ = 0.0;    // V_d at t_ns_
  Mat P_{};
  hal::TimeNs t_ns_ = 0;
  std::array<Step, 6> cache_{};  // transition and noise per step length
  std::size_t next_ = 0;
};

}  // namespace qfusion::sim
