#include "qfusion/core/bias_filter.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {

using state::kConstBias;
using state::kGmBias;
using state::kScale;

BiasFilter::BiasFilter(const FilterConfig& cfg) : cfg_(cfg) { reset(); }

void BiasFilter::reset() {
  x_.setZero();
  P_.setZero();
  P_(kConstBias, kConstBias) = cfg_.const_bias_sigma0 * cfg_.const_bias_sigma0;
  P_(kGmBias, kGmBias) = cfg_.gm_sigma * cfg_.gm_sigma;  // stationary Gauss-Markov start
  P_(kScale, kScale) = cfg_.estimate_scale_factor ? cfg_.scale_factor_sigma0 * cfg_.scale_factor_sigma0 : 0.0;
}

void BiasFilter::reinflate(double shift, std::int64_t t_ns) {
  FilterStep step;
  if (observer_ != nullptr) {
    step.kind = FilterStep::Kind::Reinflate;
    step.t_ns = t_ns;
    step.shift = shift;
    step.x_before = x_;
    step.P_before = P_;
  }
  if (dm::is_finite(shift)) x_(kConstBias) += shift;
  P_(kConstBias, kConstBias) += cfg_.const_bias_sigma0 * cfg_.const_bias_sigma0;
  if (cfg_.estimate_scale_factor) P_(kScale, kScale) += cfg_.scale_factor_sigma0 * cfg_.scale_factor_sigma0;
  condition();
  notify(step);
}

void BiasFilter::predict(double dt_s, std::int64_t t_ns) {
  if (!(dt_s > 0.0)) return;
  FilterStep step;
  if (observer_ != nullptr) {
    step.kind = FilterStep::Kind::Predict;
    step.t_ns = t_ns;
    step.dt_s = dt_s;
    step.x_before = x_;
    step.P_before = P_;
  }
  // Exact discretisation: Phi = diag(1, e^{-dt/tau}, 1), and the Gauss-Markov
  // process noise keeps its stationary variance: Qd = sigma^2 (1 - e^{-2dt/tau}).
  const double e = dm::exp(-dt_s / cfg_.gm_tau_s);
  x_(kGmBias) *= e;
  P_(kGmBias, kConstBias) *= e;
  P_(kConstBias, kGmBias) *= e;
  P_(kGmBias, kScale) *= e;
  P_(kScale, kGmBias) *= e;
  P_(kGmBias, kGmBias) = P_(kGmBias, kGmBias) * e * e + cfg_.gm_sigma * cfg_.gm_sigma * (1.0 - e * e);
  condition();
  notify(step);
}

BiasFilter::Update BiasFilter::update(double z, double a_ref, double r, double gate_sigma, std::int64_t t_ns) {
  Update u;
  RowVec H;
  H << 1.0, 1.0, cfg_.estimate_scale_factor ? a_ref : 0.0;  // [b_c, b_gm, s]
  FilterStep step;
  if (observer_ != nullptr) {
    step.kind = FilterStep::Kind::Update;
    step.t_ns = t_ns;
    step.z = z;
    step.H = H;
    step.r = r;
    step.x_before = x_;
    step.P_before = P_;
  }
  u.innovation = z - (H * x_)(0);
  const Vec PHt = P_ * H.transpose();
  const double s = (H * PHt)(0) + r;
  u.innovation_var = s;
  if (!(s > 0.0) || !dm::is_finite(u.innovation) ||
      (gate_sigma > 0.0 && u.innovation * u.innovation > gate_sigma * gate_sigma * s)) {
    notify(step);  // refused: applied stays false
    return u;
  }

  // Error-state update, injected into the nominal state, Joseph form.
  const Vec K = PHt / s;
  x_ += K * u.innovation;
  const Mat A = Mat::Identity() - K * H;
  P_ = A * P_ * A.transpose() + (K * r) * K.transpose();
  condition();
  u.applied = true;
  step.applied = true;
  notify(step);
  return u;
}

double BiasFilter::bias_variance() const {
  return P_(kConstBias, kConstBias) + 2.0 * P_(kConstBias, kGmBias) + P_(kGmBias, kGmBias);
}

double BiasFilter::measurement_prediction_variance(double a) const {
  RowVec H;
  H << 1.0, 1.0, cfg_.estimate_scale_factor ? a : 0.0;
  return (H * P_ * H.transpose())(0);
}

double BiasFilter::bias_variance_rate() const {
  // d/dt of var(b_c + b_gm) under the prediction at dt = 0.
  const double q = cfg_.gm_sigma * cfg_.gm_sigma;
  const double rate = 2.0 * (q - P_(kConstBias, kGmBias) - P_(kGmBias, kGmBias)) / cfg_.gm_tau_s;
  return rate > 0.0 ? rate : 0.0;
}

void BiasFilter::notify(FilterStep& step) const {
  if (observer_ == nullptr) return;
  step.x_after = x_;
  step.P_after = P_;
  observer_->on_filter_step(step);
}

void BiasFilter::condition() {
  // Symmetric, and no negative variances from round-off.
  const Mat sym = 0.5 * (P_ + P_.transpose());
  P_ = sym;
  for (int i = 0; i < state::kCount; ++i) {
    if (!(P_(i, i) >= 0.0)) P_(i, i) = 0.0;
  }
}

}  // namespace qfusion::core
