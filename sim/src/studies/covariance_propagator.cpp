// The consistency propagator (covariance_propagator.hpp): its own 4x4 matrix
// code and its own discretisation of the filter's model, on purpose.
#include "qfusion/sim/covariance_propagator.hpp"

#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/classical_sensor.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

using Mat = CovariancePropagator::Mat;

// (x - 1 + e^{-x}) / x^2 for x >= 0, cancellation-free.
double phi2(double x) {
  if (x < 0.1) return 0.5 - x / 6.0 + x * x / 24.0 - x * x * x / 120.0 + x * x * x * x / 720.0;
  return (x - one_minus_exp_neg(x)) / (x * x);
}
// (1 - e^{-x}) / x.
double phi1(double x) { return x > 0.0 ? one_minus_exp_neg(x) / x : 1.0; }

void mul(const Mat& a, const Mat& b, Mat& out) {
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double acc = 0.0;
      for (int m = 0; m < 4; ++m) acc += a[i][m] * b[m][j];
      out[i][j] = acc;
    }
  }
}

void symmetrise(Mat& P) {
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const double m = 0.5 * (P[i][j] + P[j][i]);
      P[i][j] = m;
      P[j][i] = m;
    }
  }
}

}  // namespace

CovariancePropagator::CovariancePropagator(const core::EngineConfig& ec) {
  beta_ = 1.0 / ec.filter.gm_tau_s;
  const double dt = 1.0 / ec.classical.rate_hz;
  qw_ = ec.classical.white_sigma * ec.classical.white_sigma * dt;
  qeta_ = 2.0 * ec.filter.gm_sigma * ec.filter.gm_sigma * beta_;
  p0c_ = ec.filter.const_bias_sigma0 * ec.filter.const_bias_sigma0;
  p0g_ = ec.filter.gm_sigma * ec.filter.gm_sigma;
  paper_ = ec.mode == core::Mode::Paper;
  out_tau_s_ = paper_ ? 0.0 : ec.filter.output_bias_tau_s;  // the engine blends in qfusion mode only
}

namespace {

// e^{-2h/T}: how much of the output blend's lag variance is left after h.
double lag_decay(double tau_s, hal::TimeNs h_ns) {
  return h_ns > 0 ? dm::exp(-2.0 * static_cast<double>(h_ns) * 1e-9 / tau_s) : 1.0;
}

}  // namespace

void CovariancePropagator::reset() {
  for (auto& r : P_) for (double& x : r) x = 0.0;
  P_[2][2] = p0c_;
  P_[3][3] = p0g_;
  t_ns_ = 0;
  updated_ = false;
  lag_var_ = 0.0;
}

void CovariancePropagator::update_at(hal::TimeNs t_ns, const hal::ShotStatus& st) {
  propagate(P_, t_ns - t_ns_);
  if (out_tau_s_ > 0.0) lag_var_ *= lag_decay(out_tau_s_, t_ns - t_ns_);
  t_ns_ = t_ns;
  const double hph = P_[2][2] + 2.0 * P_[2][3] + P_[3][3];
  double var_c = st.a_prior_sigma * st.a_prior_sigma;
  if (!paper_) {
    const double g = 1.0 + st.scale_factor;
    var_c = var_c * g * g - hph;
    if (var_c < 0.0) var_c = 0.0;
  }
  const double r = st.a_quantum_sigma * st.a_quantum_sigma + var_c;
  const double s = hph + r;
  if (!(s > 0.0)) return;
  if (out_tau_s_ > 0.0) {
    lag_var_ = updated_ ? lag_var_ + hph * hph / s : 0.0;
    updated_ = true;
  }
  double k[4] = {0.0, 0.0, (P_[2][2] + P_[2][3]) / s, (P_[3][2] + P_[3][3]) / s};
  // A = I - K H, H = [0, 0, 1, 1]; P = A P A^T + K r K^T.
  Mat A{};
  for (int i = 0; i < 4; ++i) {
    A[i][i] = 1.0;
    A[i][2] -= k[i];
    A[i][3] -= k[i];
  }
  Mat AP{};
  mul(A, P_, AP);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double acc = 0.0;
      for (int m = 0; m < 4; ++m) acc += AP[i][m] * A[j][m];
      P_[i][j] = acc + k[i] * r * k[j];
    }
  }
  symmetrise(P_);
}

void CovariancePropagator::sigmas_sq_at(hal::TimeNs t_ns, double out[kPredFields]) {
  Mat P;
  for (int i = 0; i < 4; ++i) for (int j = 0; j < 4; ++j) P[i][j] = P_[i][j];
  propagate(P, t_ns - t_ns_);
  out[kPredVelocity] = P[1][1];
  out[kPredPosition] = P[0][0];
  out[kPredBias] = P[2][2] + 2.0 * P[2][3] + P[3][3];
  if (out_tau_s_ > 0.0) out[kPredBias] += lag_var_ * lag_decay(out_tau_s_, t_ns - t_ns_);
}

void CovariancePropagator::set_state(hal::TimeNs t_ns, const Mat& P, double lag_var) {
  for (int i = 0; i < 4; ++i) for (int j = 0; j < 4; ++j) P_[i][j] = P[i][j];
  t_ns_ = t_ns;
  lag_var_ = lag_var;
}

void CovariancePropagator::propagate(Mat& P, hal::TimeNs h_ns) {
  if (h_ns <= 0) return;
  const Step& st = step(h_ns);
  Mat FP{};
  mul(st.phi, P, FP);
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double acc = 0.0;
      for (int m = 0; m < 4; ++m) acc += FP[i][m] * st.phi[j][m];
      P[i][j] = acc + st.q[i][j];
    }
  }
  symmetrise(P);
}

const CovariancePropagator::Step& CovariancePropagator::step(hal::TimeNs h_ns) {
  for (const Step& s : cache_) {
    if (s.h == h_ns) return s;
  }
  Step& s = cache_[next_];
  next_ = (next_ + 1) % cache_.size();
  s.h = h_ns;
  const double h = static_cast<double>(h_ns) * 1e-9;
  const double b = beta_;
  for (auto& r : s.phi) for (double& x : r) x = 0.0;
  for (auto& r : s.q) for (double& x : r) x = 0.0;
  // x = [e_p, e_v, db_c, db_gm]
  s.phi[0][0] = 1.0;
  s.phi[0][1] = h;
  s.phi[0][2] = h * h / 2.0;
  s.phi[0][3] = h * h * phi2(b * h);
  s.phi[1][1] = 1.0;
  s.phi[1][2] = h;
  s.phi[1][3] = h * phi1(b * h);
  s.phi[2][2] = 1.0;
  s.phi[3][3] = dm::exp(-b * h);
  // White acceleration noise on e_v.
  s.q[0][0] = qw_ * h * h * h / 3.0;
  s.q[0][1] = qw_ * h * h / 2.0;
  s.q[1][0] = s.q[0][1];
  s.q[1][1] = qw_ * h;
  // Gauss-Markov driving noise: q_eta int_0^h u u^T, u(s) = Phi(s) e_gm,
  // by 8-point Gauss-Legendre on panels of at most 10 s (the integrand is
  // a low-order polynomial times slow exponentials).
  static constexpr double kX[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
  static constexpr double kW[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
  const int panels = static_cast<int>(h / 10.0) + 1;
  const double ph = h / panels;
  for (int pnl = 0; pnl < panels; ++pnl) {
    const double mid = (pnl + 0.5) * ph;
    for (int k = 0; k < 4; ++k) {
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        const double u = mid + sgn * kX[k] * ph / 2.0;
        const double w = kW[k] * ph / 2.0 * qeta_;
        const double v[4] = {u * u * phi2(b * u), u * phi1(b * u), 0.0, dm::exp(-b * u)};
        for (int i = 0; i < 4; ++i) {
          for (int j = 0; j < 4; ++j) s.q[i][j] += w * v[i] * v[j];
        }
      }
    }
  }
  return s;
}

}  // namespace qfusion::sim
