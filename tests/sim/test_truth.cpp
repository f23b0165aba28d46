// Truth profiles: exact discretisation of the band-limited Gaussian specific
// force, its stationary statistics, the Hermite integration of v and p, and
// the sensitivity-weighted window average.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "qfusion/sim/truth.hpp"
#include "expect_abort.hpp"

using namespace qfusion;
using sim::GaussMarkovTruth;
using sim::GaussMarkovTruthConfig;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Chi-square quantile by Wilson-Hilferty (accurate to <1% of the deviation
// for dof > 100), z = +-4.75 (two-sided tail ~2e-6).
double chi2_quantile(double dof, double z) {
  const double a = 2.0 / (9.0 * dof);
  const double c = 1.0 - a + z * std::sqrt(a);
  return dof * c * c * c;
}

}  // namespace

TEST_CASE("exp_moments: closed-form integrals of s^k e^{-beta s}", "[sim][truth]") {
  // Reference: composite Simpson with 1e5 panels (relative error ~(beta dx)^4/180 < 1e-13).
  auto ref = [](double beta, double h, int k) {
    const int m = 100000;
    const double dx = h / m;
    double s = 0.0;
    for (int i = 0; i <= m; ++i) {
      const double x = i * dx;
      const double w = (i == 0 || i == m) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      s += w * std::pow(x, k) * std::exp(-beta * x);
    }
    return s * dx / 3.0;
  };
  for (double beta : {1e-6, 0.1, 1.2566, 5.0}) {
    for (double h : {2.5e-4, 5e-3, 0.79, 0.8, 1.0, 3.0, 40.0}) {
      const auto I = sim::exp_moments(beta, h);
      for (int k = 0; k < 3; ++k) {
        INFO("beta " << beta << " h " << h << " k " << k);
        CHECK(I[static_cast<std::size_t>(k)] == Approx(ref(beta, h, k)).epsilon(1e-11));
      }
    }
  }
  // Continuity across the switch between series and closed form (beta h = 1).
  const auto below = sim::exp_moments(2.0, 0.5 - 1e-12);
  const auto above = sim::exp_moments(2.0, 0.5 + 1e-12);
  for (std::size_t k = 0; k < 3; ++k) CHECK(below[k] == Approx(above[k]).epsilon(1e-10));
}

TEST_CASE("GM2 discretisation preserves the stationary covariance for any step", "[sim][truth]") {
  // Exactness test: if x ~ N(0, P) with P = diag(sigma^2, omega^2 sigma^2),
  // then Phi P Phi' + Qd = P for every h (Lyapunov identity of the exact
  // discretisation). A wrong Phi or Qd breaks it at O(1) relative error.
  const double sigma = 1.0;
  const double omega = 2.0 * kPi * 0.1;
  const double q = 4.0 * omega * omega * omega * sigma * sigma;
  const double P[2][2] = {{sigma * sigma, 0.0}, {0.0, omega * omega * sigma * sigma}};
  for (double h : {1e-5, 2.5e-4, 5e-3, 0.1, 1.0, 7.0, 100.0}) {
    const sim::Gm2Step st = sim::gm2_discretise(omega, q, h);
    double R[2][2];
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) {
        double acc = st.q[i][j];
        for (int k = 0; k < 2; ++k) {
          for (int l = 0; l < 2; ++l) acc += st.phi[i][k] * P[k][l] * st.phi[j][l];
        }
        R[i][j] = acc;
      }
    }
    INFO("h = " << h);
    CHECK(R[0][0] == Approx(P[0][0]).epsilon(1e-12));
    CHECK(R[1][1] == Approx(P[1][1]).epsilon(1e-12));
    CHECK(std::abs(R[0][1]) < 1e-12);
    // Cholesky factor reproduces Qd.
    CHECK(st.l11 * st.l11 == Approx(st.q[0][0]).epsilon(1e-12));
    CHECK(st.l11 * st.l21 == Approx(st.q[0][1]).epsilon(1e-12));
    CHECK(st.l21 * st.l21 + st.l22 * st.l22 == Approx(st.q[1][1]).epsilon(1e-12));
  }
  // Long steps forget the state: Phi -> 0, Qd -> P.
  const sim::Gm2Step far = sim::gm2_discretise(omega, q, 1000.0);
  CHECK(std::abs(far.phi[0][0]) < 1e-200);
  CHECK(far.q[0][0] == Approx(sigma * sigma).epsilon(1e-12));
}

TEST_CASE("exact discretisation agrees with a small-step Euler integration", "[sim][truth]") {
  const double omega = 2.0 * kPi * 0.1;
  const double q = 4.0 * omega * omega * omega;  // sigma_a = 1
  const double h = 0.5;
  const int steps = 200'000;
  const double dt = h / steps;
  // Mean: x' = F x from (a0, j0) = (0.7, -0.3); Euler's global error is O(dt).
  double a = 0.7, j = -0.3;
  // Covariance from 0: P' = F P + P F' + G q G'; Euler on P as well.
  double p11 = 0.0, p12 = 0.0, p22 = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double da = j, dj = -omega * omega * a - 2.0 * omega * j;
    a += dt * da;
    j += dt * dj;
    const double d11 = 2.0 * p12;
    const double d12 = p22 - omega * omega * p11 - 2.0 * omega * p12;
    const double d22 = -2.0 * omega * omega * p12 - 4.0 * omega * p22 + q;
    p11 += dt * d11;
    p12 += dt * d12;
    p22 += dt * d22;
  }
  const sim::Gm2Step st = sim::gm2_discretise(omega, q, h);
  // Euler error ~ dt * |F|^2 * h ~ 2.5e-6 * 1.6 * 0.5: a relative 1e-5 bound is safe.
  CHECK(st.phi[0][0] * 0.7 + st.phi[0][1] * -0.3 == Approx(a).epsilon(1e-5));
  CHECK(st.phi[1][0] * 0.7 + st.phi[1][1] * -0.3 == Approx(j).epsilon(1e-5));
  CHECK(st.q[0][0] == Approx(p11).epsilon(1e-5));
  CHECK(st.q[0][1] == Approx(p12).epsilon(1e-5));
  CHECK(st.q[1][1] == Approx(p22).epsilon(1e-5));
  // And the closed form of Phi itself: a(t) = e^{-w t} ((1 + w t) a0 + t j0).
  CHECK(st.phi[0][0] == Approx(std::exp(-omega * h) * (1 + omega * h)).epsilon(1e-14));
  CHECK(st.phi[0][1] == Approx(std::exp(-omega * h) * h).epsilon(1e-14));
}

TEST_CASE("GM2 truth: stationary variance of a and da/dt (chi-square)", "[sim][truth]") {
  // Steps of 20 s are ~13 correlation times (rho(20 s) = e^{-w 20}(1 + w 20)
  // = 4.6e-5), so the 20000 samples are independent N(0, sigma^2) to well
  // within the test's resolution: sum (a/sigma)^2 ~ chi-square(20000). The
  // band [q(-4.75), q(+4.75)] is a +-3.4 % band on the variance.
  GaussMarkovTruthConfig cfg{};
  cfg.sigma_a = 1.5;
  cfg.corner_hz = 0.1;
  GaussMarkovTruth truth(cfg, 0, 777);
  const double omega = truth.omega();
  constexpr int n = 20000;
  double sa = 0.0, sj = 0.0;
  hal::TimeNs t = 0;
  for (int i = 0; i < n; ++i) {
    t += 20'000'000'000;
    const sim::TruthPoint& p = truth.step_to(t);
    sa += (p.a / cfg.sigma_a) * (p.a / cfg.sigma_a);
    sj += (p.jerk / (omega * cfg.sigma_a)) * (p.jerk / (omega * cfg.sigma_a));
  }
  CHECK(sa > chi2_quantile(n, -4.75));
  CHECK(sa < chi2_quantile(n, 4.75));
  CHECK(sj > chi2_quantile(n, -4.75));
  CHECK(sj < chi2_quantile(n, 4.75));
}

TEST_CASE("GM2 truth at the 200 Hz step: variance and lag correlation", "[sim][truth]") {
  // 2000 s of 5 ms steps. The sample variance of a correlated Gaussian series
  // of length T has variance 2 sigma^4 int rho^2 / T; for rho(tau) =
  // e^{-w|tau|}(1 + w|tau|), int rho^2 dtau = 5/(2 w), so SE = sigma^2
  // sqrt(5/(w T)) = 6.3 % here; we allow 5 SE. The lag-1 s autocorrelation
  // rho(1 s) = e^{-w}(1 + w) = 0.870 has a similar SE (Bartlett), ~0.02.
  GaussMarkovTruthConfig cfg{};
  GaussMarkovTruth truth(cfg, 0, 4242);
  const double omega = truth.omega();
  const hal::TimeNs dt = 5'000'000;
  const int n = 400'000;
  std::vector<double> a(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) a[static_cast<std::size_t>(i)] = truth.step_to((i + 1) * dt).a;
  double s2 = 0.0;
  for (double x : a) s2 += x * x;
  const double var = s2 / n;
  const double T = n * 5e-3;
  CHECK(std::abs(var - 1.0) < 5.0 * std::sqrt(5.0 / (omega * T)));
  double c = 0.0;
  const int lag = 200;
  for (int i = 0; i + lag < n; ++i) c += a[static_cast<std::size_t>(i)] * a[static_cast<std::size_t>(i + lag)];
  const double rho = c / (n - lag) / var;
  CHECK(std::abs(rho - std::exp(-omega) * (1.0 + omega)) < 0.1);
}

TEST_CASE("GM2 truth: deterministic path, monotonic time, odd steps", "[sim][truth]") {
  GaussMarkovTruthConfig cfg{};
  cfg.sigma_a = 0.0;  // no noise: a follows the homogeneous solution exactly
  GaussMarkovTruth truth(cfg, 1'000'000'000, 1);
  truth.set_state(0.4, 0.1);
  const double w = truth.omega();
  // Odd steps of every size, including ones that hit the cache repeatedly.
  hal::TimeNs t = 1'000'000'000;
  for (hal::TimeNs step : {1'300'000, 250'000, 250'000, 3'450'000, 5'000'000, 5'000'000, 1}) t += step;
  truth.step_to(t);
  const double tau = static_cast<double>(t - 1'000'000'000) * 1e-9;
  CHECK(truth.state().a == Approx(std::exp(-w * tau) * ((1 + w * tau) * 0.4 + tau * 0.1)).epsilon(1e-13));
  // Stepping backwards is a caller bug: the model library aborts with the reason.
  const auto back = test::run_expecting_abort([&] { truth.advance_to(t - 1); });
  CHECK(back.aborted);
  CHECK(back.stderr_text.find("GaussMarkovTruth: time went backwards") != std::string::npos);
  CHECK(truth.advance_to(t).a == truth.state().a);  // same time: no step, no draw
  // Same seed, same path, whatever the grouping of the calls (odd steps,
  // repeated times, more steps than one batch of deviates): advance() over
  // the whole list against step_to() time by time (its own code).
  GaussMarkovTruth x(GaussMarkovTruthConfig{}, 0, 9), y(GaussMarkovTruthConfig{}, 0, 9);
  std::vector<hal::TimeNs> times;
  for (int i = 1; i <= 300; ++i) {
    times.push_back(hal::TimeNs{i} * 5'000'000 + (i % 7 == 0 ? 1'300'000 : 0));
    if (i % 11 == 0) times.push_back(times.back());
  }
  std::vector<sim::TruthPoint> out(times.size());
  x.advance(times, out);
  for (std::size_t i = 0; i < times.size(); ++i) {
    const sim::TruthPoint p = y.step_to(times[i]);
    REQUIRE(p.a == out[i].a);
    REQUIRE(p.v == out[i].v);
    REQUIRE(p.p == out[i].p);
  }
}

TEST_CASE("Hermite rule is exact for a cubic specific force", "[sim][truth]") {
  // a(t) = c0 + c1 t + c2 t^2 + c3 t^3 over uneven steps: v and p to rounding.
  const double c0 = 0.3, c1 = -0.2, c2 = 0.05, c3 = -0.004;
  auto A = [&](double t) { return c0 + t * (c1 + t * (c2 + t * c3)); };
  auto J = [&](double t) { return c1 + t * (2 * c2 + t * 3 * c3); };
  auto V = [&](double t) { return t * (c0 + t * (c1 / 2 + t * (c2 / 3 + t * c3 / 4))); };
  auto P = [&](double t) { return t * t * (c0 / 2 + t * (c1 / 6 + t * (c2 / 12 + t * c3 / 20))); };
  sim::TruthPoint s{};
  s.a = A(0);
  s.jerk = J(0);
  double t = 0.0;
  for (double h : {0.005, 0.0013, 0.00025, 0.5, 2.0, 0.005}) {
    t += h;
    sim::hermite_step(s, h, A(t), J(t));
  }
  CHECK(s.v == Approx(V(t)).epsilon(1e-13));
  CHECK(s.p == Approx(P(t)).epsilon(1e-13));
}

TEST_CASE("Hermite velocity and position against the analytic sinusoid", "[sim][truth]") {
  // a = A sin(W t + phi), 5 ms steps, 100 s. The Hermite rule's local error
  // is h^5 a''''/720, and for a periodic input the local errors telescope:
  // the global velocity error is about (h^4/720) |a'''(t) - a'''(0)|
  // <= 2 A W^3 h^4 / 720 = 3.4e-9 m/s for f = 2 Hz; the trapezoid's is
  // (h^2/12) |a'(t) - a'(0)| ~ 5e-5 m/s. We require 1e-8 (and far better
  // than the trapezoid, which we also run here).
  sim::SineTruthConfig cfg{};
  cfg.amplitude = 1.0;
  cfg.frequency_hz = 2.0;
  cfg.phase_rad = 0.3;
  cfg.offset = 0.05;
  sim::SineTruth truth(cfg, 0);
  double v_trap = 0.0, a_prev = truth.state().a;
  double max_dv = 0.0, max_dp = 0.0, max_dv_trap = 0.0;
  for (int i = 1; i <= 20000; ++i) {
    const hal::TimeNs t = hal::TimeNs{i} * 5'000'000;
    const sim::TruthPoint p = truth.advance_to(t);
    const sim::TruthPoint e = truth.exact(t);
    v_trap += 0.005 * (a_prev + p.a) / 2.0;
    a_prev = p.a;
    max_dv = std::max(max_dv, std::abs(p.v - e.v));
    max_dp = std::max(max_dp, std::abs(p.p - e.p));
    max_dv_trap = std::max(max_dv_trap, std::abs(v_trap - e.v));
  }
  CHECK(max_dv < 1e-8);
  CHECK(max_dp < 1e-6);  // the velocity error integrated over 100 s
  CHECK(max_dv_trap > 1000.0 * max_dv);
}

TEST_CASE("window quadrature: weights, linear exactness, sinusoid", "[sim][truth]") {
  const hal::TimeNs two_T = 2'000'000;
  for (int m : {4, 8, 16, 64}) {
    const sim::WindowQuadrature quad(two_T, m);
    double sum = 0.0;
    for (int j = 0; j < quad.nodes(); ++j) sum += quad.weight(j);
    CHECK(sum == Approx(1.0).epsilon(1e-15));
  }
  const auto six = test::run_expecting_abort([&] { const sim::WindowQuadrature bad(two_T, 6); });
  CHECK(six.aborted);
  CHECK(six.stderr_text.find("WindowQuadrature: substeps must be a multiple of 4") != std::string::npos);
  // a_eff of a sinusoid: (1/T^2) int g(tau) sin(W (t0 + tau) + phi) dtau
  //   = sin(W (t0 + T) + phi) * (2 (1 - cos W T) / (W T)^2).
  // Simpson's error with 8 sub-steps at f = 50 Hz (W T = 0.31): ~(h^4/180) W^4
  // ~ 4e-9 relative; require 1e-7.
  sim::SineTruthConfig cfg{};
  cfg.amplitude = 2.0;
  cfg.frequency_hz = 50.0;
  cfg.phase_rad = 0.4;
  sim::SineTruth truth(cfg, 0);
  const sim::WindowQuadrature quad(two_T, 8);
  const hal::TimeNs t0 = 12'301'300'000;
  const double a_eff = sim::window_average(truth, quad, t0);
  const double W = 2.0 * kPi * 50.0, T = 1e-3;
  const double expect = 2.0 * std::sin(W * (12.3013 + T) + 0.4) * 2.0 * (1.0 - std::cos(W * T)) / (W * T * W * T);
  CHECK(a_eff == Approx(expect).margin(1e-7));
}
