// The two-filter smoother of the window acceleration (window_smoother.hpp;
// docs/method.md, "The smoothed window prediction").
#include "qfusion/core/window_smoother.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

constexpr double kNsToS = 1e-9;
// The Riccati iteration from a large start converges geometrically at the
// square of the closed loop's pole: 1e-13 within a few thousand steps even
// for a 50 ms time scale at 4 kHz; the cap bounds the work.
constexpr int kMaxRiccati = 200000;
constexpr double kRiccatiTol = 1e-13;
// A restarted forward filter is used once its transient is below this
// fraction of the initial error.
constexpr double kTransient = 1e-6;

bool within(double x, double tol) { return x <= tol && -x <= tol; }

// Plain 2x2 matrices (row-major a b / c d): same operations, same bits on
// every target.
struct M2 {
  double a, b, c, d;
};
M2 mul(const M2& x, const M2& y) {
  return {x.a * y.a + x.b * y.c, x.a * y.b + x.b * y.d, x.c * y.a + x.d * y.c, x.c * y.b + x.d * y.d};
}
M2 inverse(const M2& x) {
  const double det = x.a * x.d - x.b * x.c;
  return {x.d / det, -x.b / det, -x.c / det, x.a / det};
}
M2 phi(double dt) { return {1.0, dt, 0.0, 1.0}; }
M2 phi_t(double dt) { return {1.0, 0.0, dt, 1.0}; }
M2 process_noise(double q, double dt) {
  const double dt2 = dt * dt;
  return {q * dt2 * dt / 3.0, q * dt2 / 2.0, q * dt2 / 2.0, q * dt};
}
// The information Y at a sample moved to dt earlier: Phi^T (I + Y Q)^-1 Y Phi;
// g receives Phi^T (I + Y Q)^-1, which moves the information vector.
M2 move_earlier(const M2& y, double q, double dt, M2& g) {
  const M2 yq = mul(y, process_noise(q, dt));
  g = mul(phi_t(dt), inverse({1.0 + yq.a, yq.b, yq.c, 1.0 + yq.d}));
  return mul(mul(g, y), phi(dt));
}

}  // namespace

void WindowSmoother::configure(double rate_hz, double white_var, double span_s, double half_interrogation_s,
                               double max_gap_s) {
  h_ = 1.0 / rate_hz;
  period_ns_ = static_cast<hal::TimeNs>(dm::round_half_away(1e9 / rate_hz));
  r_ = white_var;
  T_ = half_interrogation_s;
  max_gap_ns_ = static_cast<hal::TimeNs>(dm::round_half_away(max_gap_s * 1e9));
  const double n = dm::round_half_away(span_s * rate_hz);
  span_ = n < 2.0 ? 2 : (n > static_cast<double>(kMaxSpan) ? kMaxSpan : static_cast<std::size_t>(n));
  q_ = 0.0;
  fwd_ = SmootherForward{};
}

void WindowSmoother::set_q(double q) {
  if (q == q_ || !(q > 0.0) || !(r_ > 0.0)) return;
  q_ = q;
  ++epoch_;
  fwd_.n = 0;  // the forward filter restarts with the new gains
  steady_state_forward();
  backward_table();
}

void WindowSmoother::steady_state_forward() {
  // Prior covariance M iterated to the fixed point of the Riccati equation.
  const double h = h_, h2 = h * h;
  double m00 = 1e6 * r_, m01 = 0.0, m11 = 1e6 * r_ / h2;
  for (int it = 0; it < kMaxRiccati; ++it) {
    const double s = m00 + r_;
    const double k1 = m01 / s;
    const double p00 = m00 * r_ / s, p01 = m01 * r_ / s, p11 = m11 - k1 * m01;
    const double n00 = p00 + 2.0 * h * p01 + h2 * p11 + q_ * h2 * h / 3.0;
    const double n01 = p01 + h * p11 + q_ * h2 / 2.0;
    const double n11 = p11 + q_ * h;
    const bool done = within(n00 - m00, kRiccatiTol * n00) && within(n11 - m11, kRiccatiTol * n11);
    m00 = n00;
    m01 = n01;
    m11 = n11;
    if (done) break;
  }
  const double s = m00 + r_;
  k0_ = m00 / s;
  k1_ = m01 / s;
  p00_ = m00 * r_ / s;
  p01_ = m01 * r_ / s;
  p11_ = m11 - k1_ * m01;
  inv_s_ = 1.0 / s;
  // Closed loop of the error, (I - K H) Phi(h): trace and determinant.
  const double tr = (1.0 - k0_) + (1.0 - k1_ * h);
  const double det = 1.0 - k0_;
  const double disc = tr * tr - 4.0 * det;
  const double rho = disc < 0.0 ? dm::sqrt(det) : 0.5 * (tr + dm::sqrt(disc));
  double n = rho > 0.0 && rho < 1.0 ? dm::log(kTransient) / dm::log(rho) : 1.0;
  const double cap = static_cast<double>(ClassicalRing::kCapacity / 2);
  if (!(n < cap)) n = cap;
  n_conv_ = static_cast<std::uint32_t>(n) + 1u;
}

void WindowSmoother::backward_table() {
  // Information at sample i (0: the first after the centre) from samples
  // i .. span-1: Y_i = M_i+1 Y_i+1 Phi + H^T H / r, with M_i+1 the mover of
  // the information vector, so y~_0 = sum_i (M_1 ... M_i) H^T y_i / r.
  std::array<M2, kMaxSpan> movers{};
  M2 y{1.0 / r_, 0.0, 0.0, 0.0};
  for (std::size_t i = span_ - 1; i > 0; --i) {
    M2 g{};
    y = move_earlier(y, q_, h_, g);
    y.a += 1.0 / r_;
    movers[i] = g;
  }
  y00_ = y.a;
  y01_ = 0.5 * (y.b + y.c);
  y11_ = y.d;
  M2 c{1.0, 0.0, 0.0, 1.0};
  u0_[0] = 1.0 / r_;
  u1_[0] = 0.0;
  for (std::size_t i = 1; i < span_; ++i) {
    c = mul(c, movers[i]);
    u0_[i] = c.a / r_;
    u1_[i] = c.c / r_;
  }
}

SmoothedWindow WindowSmoother::predict(const ClassicalRing& ring, hal::TimeNs t_mid) const {
  SmoothedWindow out;
  if (!has_q()) return out;
  const std::ptrdiff_t found = ring.last_at_or_before(t_mid);
  const std::size_t n = span_;
  if (found < 0 || static_cast<std::size_t>(found) < n || static_cast<std::size_t>(found) + n >= ring.size()) {
    return out;
  }
  const auto m = static_cast<std::size_t>(found);
  const BufferedSample& at_m = ring.at(m);
  const BufferedSample& after = ring.at(m + 1);
  const BufferedSample& last = ring.at(m + n);
  // One forward run (same gains, no restart) from before the innovation
  // test's first sample, converged there, to the span's end.
  if (last.fwd_epoch != epoch_ || last.fwd_n < 2 * n + n_conv_) return out;
  // The backward table is for the nominal spacing: no sample lost.
  const hal::TimeNs spread = last.t - after.t - static_cast<hal::TimeNs>(n - 1) * period_ns_;
  if (spread > period_ns_ / 2 || spread < -period_ns_ / 2) return out;
  // The model must explain the forward innovations around the window.
  const double dof = 2.0 * static_cast<double>(n);
  const double nis = last.fwd_nis - ring.at(m - n).fwd_nis;
  if (!(nis <= dof + kNisSigmas * dm::sqrt(2.0 * dof))) return out;

  // Forward estimate moved from sample m to the centre.
  const double df = static_cast<double>(t_mid - at_m.t) * kNsToS;
  const double xf0 = at_m.fwd_a + at_m.fwd_j * df, xf1 = at_m.fwd_j;
  const M2 qf = process_noise(q_, df);
  const M2 pf{p00_ + 2.0 * df * p01_ + df * df * p11_ + qf.a, p01_ + df * p11_ + qf.b, p01_ + df * p11_ + qf.c,
              p11_ + qf.d};
  // Backward information at sample m + 1, moved back to the centre.
  double v0 = 0.0, v1 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double y = ring.at(m + 1 + i).accel;
    v0 += u0_[i] * y;
    v1 += u1_[i] * y;
  }
  const double db = static_cast<double>(after.t - t_mid) * kNsToS;
  M2 g{};
  const M2 yb = move_earlier({y00_, y01_, y01_, y11_}, q_, db, g);
  const double w0 = g.a * v0 + g.b * v1, w1 = g.c * v0 + g.d * v1;
  // Information-form combination.
  const M2 pf_inv = inverse(pf);
  const M2 lam{pf_inv.a + yb.a, pf_inv.b + yb.b, pf_inv.c + yb.c, pf_inv.d + yb.d};
  const double r0 = pf_inv.a * xf0 + pf_inv.b * xf1 + w0;
  const double r1 = pf_inv.c * xf0 + pf_inv.d * xf1 + w1;
  const M2 ps = inverse(lam);
  const double accel = ps.a * r0 + ps.b * r1;
  // The window average differs from a(centre) by what the jerk's walk does
  // within +-T: variance q T^3 / 126 for the triangular g.
  const double var = ps.a + q_ * T_ * T_ * T_ / 126.0;
  if (!dm::is_finite(accel) || !(var > 0.0) || !dm::is_finite(var)) return out;
  out.ok = true;
  out.accel = accel;
  out.var = var;
  out.white_factor = var / r_;
  return out;
}

}  // namespace qfusion::core
