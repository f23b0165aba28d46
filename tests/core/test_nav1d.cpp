// Nav1D: trapezoidal integration.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "qfusion/core/nav1d.hpp"
#include "rng.hpp"

using qfusion::core::Nav1D;
using qfusion::hal::TimeNs;
using qfusion::testsupport::Rng;

TEST_CASE("Nav1D first call only sets the start", "[nav]") {
  Nav1D nav;
  nav.reset(1.5, -2.0);
  CHECK_FALSE(nav.started());
  nav.step(123'456'789, 9.81);
  CHECK(nav.started());
  CHECK(nav.velocity() == 1.5);
  CHECK(nav.position() == -2.0);
  nav.reset();
  CHECK_FALSE(nav.started());
  CHECK(nav.velocity() == 0.0);
  CHECK(nav.position() == 0.0);
}

TEST_CASE("Nav1D is exact for constant acceleration", "[nav]") {
  // v = v0 + a t and p = p0 + v0 t + a t^2 / 2: the trapezoid rule integrates
  // the constant a and the linear v exactly, for any step sizes.
  Rng rng(61);
  for (int trial = 0; trial < 20; ++trial) {
    const double a = rng.uniform(-20.0, 20.0), v0 = rng.uniform(-5.0, 5.0), p0 = rng.uniform(-100.0, 100.0);
    Nav1D nav;
    nav.reset(v0, p0);
    const TimeNs t0 = 5'000'000'000 + rng.integer(0, 1'000'000);
    TimeNs t = t0;
    nav.step(t, a);
    for (int i = 0; i < 2000; ++i) {
      t += rng.integer(1'000'000, 20'000'000);
      nav.step(t, a);
    }
    const double T = static_cast<double>(t - t0) * 1e-9;
    CHECK(nav.velocity() == Approx(v0 + a * T).epsilon(1e-11).margin(1e-11));
    CHECK(nav.position() == Approx(p0 + v0 * T + 0.5 * a * T * T).epsilon(1e-11).margin(1e-10));
  }
}

TEST_CASE("Nav1D for linear acceleration: v exact, p off by the trapezoid error", "[nav]") {
  // a = alpha + beta t: v = v0 + alpha t + beta t^2/2 is exact (a is linear).
  // p integrates the quadratic v by trapezoids: each step of length h
  // overestimates by h^3 v'' / 12 = h^3 beta / 12, so
  //   p = p_exact + beta / 12 * sum h_i^3.
  Rng rng(62);
  for (int trial = 0; trial < 20; ++trial) {
    const double alpha = rng.uniform(-5.0, 5.0);
    const double beta = rng.uniform(0.1, 2.0) * (trial % 4 < 2 ? 1.0 : -1.0);
    Nav1D nav;
    nav.reset(0.0, 0.0);
    const TimeNs t0 = 1'000'000'000;
    TimeNs t = t0;
    nav.step(t, alpha);
    double sum_h3 = 0.0;
    const bool uniform = trial % 2 == 0;
    for (int i = 0; i < 3000; ++i) {
      const TimeNs h = uniform ? 5'000'000 : rng.integer(1'000'000, 50'000'000);
      t += h;
      const double hs = static_cast<double>(h) * 1e-9;
      sum_h3 += hs * hs * hs;
      nav.step(t, alpha + beta * static_cast<double>(t - t0) * 1e-9);
    }
    const double T = static_cast<double>(t - t0) * 1e-9;
    const double v_exact = alpha * T + 0.5 * beta * T * T;
    const double p_exact = 0.5 * alpha * T * T + beta * T * T * T / 6.0;
    const double p_err = beta / 12.0 * sum_h3;
    // rounding: 3000 steps of a few operations on values up to |p|
    const double round_p = 4.0 * 3000 * 2.2e-16 * (std::fabs(p_exact) + 1.0);
    const double round_v = 4.0 * 3000 * 2.2e-16 * (std::fabs(v_exact) + 1.0);
    INFO("trial " << trial << ", T = " << T << ", trapezoid error " << p_err << ", rounding " << round_p);
    CHECK(nav.velocity() == Approx(v_exact).margin(round_v));
    CHECK(nav.position() - p_exact == Approx(p_err).margin(round_p));
    CHECK(std::fabs(p_err) > 20.0 * round_p);
  }
}
