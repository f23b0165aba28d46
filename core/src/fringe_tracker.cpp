// The fringe offset and contrast tracker (fringe_tracker.hpp).
#include "qfusion/core/fringe_tracker.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

constexpr double kGateSigma = 5.0;
constexpr double kMinContrast = 0.05;  // below this the fringe is gone, not dimmer
constexpr double kMaxContrast = 1.5;   // no clip at 1: a clipped estimate would be biased
constexpr double kReinflateSigma = 0.02;  // what a run of outliers re-opens, on offset and contrast

}  // namespace

FringeTracker::FringeTracker(const AtomConfig& atom, const FringeTrackConfig& cfg) : cfg_(cfg) {
  x_.setZero();
  P_.setZero();
  x_(0) = atom.offset;
  x_(1) = atom.contrast;
  P_(0, 0) = cfg.offset_sigma0 * cfg.offset_sigma0;
  P_(1, 1) = cfg.contrast_sigma0 * cfg.contrast_sigma0;
  P_(2, 2) = cfg.rate_sigma0 * cfg.rate_sigma0;
  P_(3, 3) = P_(2, 2);
}

void FringeTracker::predict(double dt) {
  // x' = F x with F = [I, dt I; 0, I]; the rates take a random walk of
  // rate_drift_sigma^2 per second (integrated into the levels), the levels
  // one of drift_sigma^2.
  for (int i = 0; i < 2; ++i) x_(i) += dt * x_(i + 2);
  Mat F = Mat::Identity();
  F(0, 2) = dt;
  F(1, 3) = dt;
  const double qr = cfg_.rate_drift_sigma * cfg_.rate_drift_sigma;
  const double ql = cfg_.drift_sigma * cfg_.drift_sigma;
  Mat Q = Mat::Zero();
  for (int i = 0; i < 2; ++i) {
    Q(i, i) = ql * dt + qr * dt * dt * dt / 3.0;
    Q(i, i + 2) = qr * dt * dt / 2.0;
    Q(i + 2, i) = Q(i, i + 2);
    Q(i + 2, i + 2) = qr * dt;
  }
  P_ = F * P_ * F.transpose() + Q;
}

FringeUpdate FringeTracker::update(double t_s, double signal, double phase, double phase_var,
                                   double signal_var) {
  if (!dm::is_finite(signal) || !dm::is_finite(phase) || !(phase_var >= 0.0) ||
      !(phase_var <= cfg_.max_phase_sigma * cfg_.max_phase_sigma) || !(signal_var >= 0.0)) {
    return FringeUpdate::Skipped;
  }
  if (started_ && t_s > t_s_) predict(t_s - t_s_);
  started_ = true;
  t_s_ = t_s;

  const double damp = dm::exp(-0.5 * phase_var);
  const double h1 = dm::sin(phase) * damp;  // H = [1, E sin, 0, 0]
  const double d2 = damp * damp;
  double var_sin = 0.5 * (1.0 - dm::cos(2.0 * phase) * d2 * d2) - h1 * h1;
  if (var_sin < 0.0) var_sin = 0.0;
  const double r = x_(1) * x_(1) * var_sin + signal_var;
  const double innovation = signal - (x_(0) + x_(1) * h1);
  Eigen::Matrix<double, 1, kStates> H;
  H << 1.0, h1, 0.0, 0.0;
  const Vec PHt = P_ * H.transpose();
  const double S = (H * PHt)(0) + r;
  if (!(S > 0.0)) return FringeUpdate::Skipped;
  if (innovation * innovation > kGateSigma * kGateSigma * S) {
    if (++outlier_run_ >= kReinflateAfter) {
      outlier_run_ = 0;
      P_(0, 0) += kReinflateSigma * kReinflateSigma;
      P_(1, 1) += kReinflateSigma * kReinflateSigma;
    }
    return FringeUpdate::Outlier;
  }
  outlier_run_ = 0;

  const Vec K = PHt / S;
  x_ += K * innovation;
  const Mat A = Mat::Identity() - K * H;
  P_ = A * P_ * A.transpose() + (K * r) * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose()).eval();
  // Keep the estimate where the inverse model is defined.
  if (x_(1) < kMinContrast) x_(1) = kMinContrast;
  if (x_(1) > kMaxContrast) x_(1) = kMaxContrast;
  if (x_(0) > 1.0) x_(0) = 1.0;
  if (x_(0) < -1.0) x_(0) = -1.0;
  return FringeUpdate::Applied;
}

}  // namespace qfusion::core
