// The smoother's process model: the bias filter's state [b_c, b_gm, s]
// (core/bias_filter.hpp) augmented with the integral of the output's error,
//   Iv' = b_c + b_gm + s a(t),   Ip' = Iv,
// so that the smoothed velocity and position have a covariance. Over an
// interval dt the classical acceleration a(t) is the straight line between
// its samples, integrated as core::Nav1D integrates (trapezoid), and the
// Gauss-Markov part is discretised exactly (docs/method.md, "Smoothing a
// recorded session").
#pragma once

#include <Eigen/Core>

namespace qfusion::smoother {

enum Index : int { kConst = 0, kGm = 1, kScale = 2, kIv = 3, kIp = 4 };
inline constexpr int kStates = 5;

using Vec5 = Eigen::Matrix<double, kStates, 1>;
using Mat5 = Eigen::Matrix<double, kStates, kStates>;

struct Transition {
  Mat5 F = Mat5::Identity();     // x(t + dt) = F x(t) + w
  Mat5 Finv = Mat5::Identity();  // F^-1, in closed form
  Mat5 Q = Mat5::Zero();         // cov(w)
};

class AugmentedModel {
 public:
  AugmentedModel(double gm_tau_s, double gm_sigma);

  // The transition over dt with a(t) going linearly from a0 to a1.
  void transition(double dt_s, double a0, double a1, Transition& out);

 private:
  struct NoiseCache {
    double dt = -1.0;
    Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();  // over (b_gm, Iv, Ip)
  };
  const Eigen::Matrix3d& gm_noise(double dt_s);

  double beta_;   // 1 / tau
  double sigma_;  // stationary sigma of b_gm
  NoiseCache cache_[4];
  int next_slot_ = 0;
};

// (1 - e^-x) / x and (x - 1 + e^-x) / x^2, accurate for small x (x >= 0).
double phi1(double x);
double phi2(double x);

}  // namespace qfusion::smoother
