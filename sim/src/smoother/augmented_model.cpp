#include "qfusion/smoother/augmented_model.hpp"

#include <cmath>

namespace qfusion::smoother {

double phi1(double x) { return x > 0.0 ? -std::expm1(-x) / x : 1.0; }

double phi2(double x) {
  if (x < 0.1) {
    // Series of (x - 1 + e^-x)/x^2 = sum_k (-x)^k / (k + 2)!: the direct form
    // cancels; eight terms leave < 1e-15 relative at x = 0.1.
    double term = 0.5, sum = 0.0;
    for (int k = 0; k < 8; ++k) {
      sum += term;
      term *= -x / static_cast<double>(k + 3);
    }
    return sum;
  }
  return (x + std::expm1(-x)) / (x * x);
}

AugmentedModel::AugmentedModel(double gm_tau_s, double gm_sigma) : beta_(1.0 / gm_tau_s), sigma_(gm_sigma) {}

const Eigen::Matrix3d& AugmentedModel::gm_noise(double dt_s) {
  for (const NoiseCache& c : cache_) {
    if (c.dt == dt_s) return c.Q;
  }
  NoiseCache& c = cache_[next_slot_];
  next_slot_ = (next_slot_ + 1) % 4;
  c.dt = dt_s;
  // Q = q int_0^dt k(u) k(u)^T du, q = 2 sigma^2 beta, with the response of
  // (b_gm, Iv, Ip) at dt to a unit impulse u before it:
  // k(u) = [e^-bu, u phi1(bu), u^2 phi2(bu)]. The integrand is smooth on the
  // scale 1/beta: 8-point Gauss-Legendre on pieces with beta h <= 0.5 is
  // exact to rounding.
  static constexpr double kNode[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                      0.9602898564975363};
  static constexpr double kWeight[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                        0.1012285362903763};
  const double x_total = beta_ * dt_s;
  int pieces = static_cast<int>(std::ceil(x_total / 0.5));
  if (pieces < 1) pieces = 1;
  if (pieces > 100000) pieces = 100000;
  const double h = dt_s / pieces;
  Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
  for (int p = 0; p < pieces; ++p) {
    const double mid = (p + 0.5) * h;
    for (int i = 0; i < 4; ++i) {
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        const double u = mid + sgn * 0.5 * h * kNode[i];
        const double bu = beta_ * u;
        const Eigen::Vector3d k(std::exp(-bu), u * phi1(bu), u * u * phi2(bu));
        acc += (0.5 * h * kWeight[i]) * (k * k.transpose());
      }
    }
  }
  c.Q = (2.0 * sigma_ * sigma_ * beta_) * acc;
  // The b_gm variance exactly as the bias filter discretises it.
  const double e = std::exp(-x_total);
  c.Q(0, 0) = sigma_ * sigma_ * (1.0 - e * e);
  return c.Q;
}

void AugmentedModel::transition(double dt, double a0, double a1, Transition& out) {
  const double x = beta_ * dt;
  const double e = std::exp(-x);
  const double f1 = dt * phi1(x);        // int_0^dt e^-bu du
  const double f2 = dt * dt * phi2(x);   // int_0^dt int_0^r e^-bu du dr
  const double A1 = 0.5 * (a0 + a1) * dt;          // Nav1D's velocity step
  const double A2 = 0.25 * (a0 + a1) * dt * dt;    // Nav1D's position step (v0 = 0)
  Mat5& F = out.F;
  F.setIdentity();
  F(kGm, kGm) = e;
  F(kIv, kConst) = dt;
  F(kIv, kGm) = f1;
  F(kIv, kScale) = A1;
  F(kIp, kConst) = 0.5 * dt * dt;
  F(kIp, kGm) = f2;
  F(kIp, kScale) = A2;
  F(kIp, kIv) = dt;
  Mat5& G = out.Finv;
  G.setIdentity();
  G(kGm, kGm) = 1.0 / e;
  G(kIv, kConst) = -dt;
  G(kIv, kGm) = -f1 / e;
  G(kIv, kScale) = -A1;
  G(kIp, kIv) = -dt;
  G(kIp, kConst) = 0.5 * dt * dt;
  G(kIp, kGm) = (dt * f1 - f2) / e;
  G(kIp, kScale) = dt * A1 - A2;
  out.Q.setZero();
  const Eigen::Matrix3d& q = gm_noise(dt);
  const int idx[3] = {kGm, kIv, kIp};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.Q(idx[i], idx[j]) = q(i, j);
  }
}

}  // namespace qfusion::smoother
