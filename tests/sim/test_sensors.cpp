// Classical and atom sensor models.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/sim/atom_sensor.hpp"
#include "qfusion/sim/classical_sensor.hpp"

using namespace qfusion;
using sim::ClassicalSensor;
using sim::ClassicalSensorConfig;

namespace {
constexpr hal::TimeNs kPeriod = 5'000'000;
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TEST_CASE("classical: constant bias and white noise statistics", "[sim][classical]") {
  ClassicalSensorConfig cfg{};
  cfg.gm_sigma = 0.0;  // isolate b_const + w
  ClassicalSensor s(cfg, kPeriod, 11, 12);
  constexpr int n = 400'000;
  double s1 = 0.0, s2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double y = s.sample(0.0).accel;
    s1 += y;
    s2 += y * y;
  }
  const double mean = s1 / n, var = s2 / n - mean * mean;
  const double sw = cfg.white_sigma;
  // SE(mean) = sigma/sqrt(n) = 2.2e-6; SE(var) = sigma^2 sqrt(2/n).
  CHECK(std::abs(mean - 1e-3) < 5.0 * sw / std::sqrt(n));
  CHECK(std::abs(var - sw * sw) < 5.0 * sw * sw * std::sqrt(2.0 / n));
  CHECK(s.bias() == 1e-3);
}

TEST_CASE("classical: Gauss-Markov bias is exact and has autocorrelation e^{-dt/tau}", "[sim][classical]") {
  ClassicalSensorConfig cfg{};
  cfg.white_sigma = 0.0;
  cfg.const_bias = 0.0;
  SECTION("the default model's exact step") {
    ClassicalSensor s(cfg, kPeriod, 1, 2);
    const double phi = std::exp(-5e-3 / 2000.0);
    CHECK(s.gm_phi() == Approx(phi).epsilon(1e-15));
    CHECK(s.gm_step_sigma() * s.gm_step_sigma() == Approx(1e-6 * (1.0 - phi * phi)).epsilon(1e-9));
  }
  SECTION("statistics over 10000 correlation times") {
    // tau = 0.5 s at 200 Hz: phi = e^{-0.01}. n = 1e6 samples. Effective
    // number of independent samples for the variance n (1 - phi^2)/(1 + phi^2)
    // = 9.9e3, so SE(var) = sigma^2 sqrt(2/9.9e3) = 1.4 %. Bartlett's SE of
    // the lag-k autocorrelation of an AR(1):
    //   var = [(1 + phi^2)(1 - phi^2k)/(1 - phi^2) - 2 k phi^2k] / n,
    // 7.8e-3 at k = 100 (one tau). Tolerances are 5 SE.
    cfg.gm_tau_s = 0.5;
    ClassicalSensor s(cfg, kPeriod, 3, 4);
    constexpr int n = 1'000'000;
    std::vector<double> b(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) b[static_cast<std::size_t>(i)] = s.sample(0.0).accel;
    double s2 = 0.0;
    for (double x : b) s2 += x * x;
    const double var = s2 / n;
    const double sig2 = cfg.gm_sigma * cfg.gm_sigma;
    const double phi = std::exp(-0.01);
    CHECK(std::abs(var / sig2 - 1.0) < 5.0 * std::sqrt(2.0 * (1 + phi * phi) / ((1 - phi * phi) * n)));
    for (int k : {1, 50, 100, 300}) {
      double c = 0.0;
      for (int i = 0; i + k < n; ++i) c += b[static_cast<std::size_t>(i)] * b[static_cast<std::size_t>(i + k)];
      const double rho = c / (n - k) / var;
      const double p2k = std::pow(phi, 2 * k);
      const double se = std::sqrt(((1 + phi * phi) * (1 - p2k) / (1 - phi * phi) - 2 * k * p2k) / n);
      INFO("lag " << k << " rho " << rho << " expected " << std::pow(phi, k) << " se " << se);
      CHECK(std::abs(rho - std::pow(phi, k)) < 5.0 * se + 1e-12);
    }
  }
}

TEST_CASE("classical: drawn constant bias, scale factor, quantisation, saturation", "[sim][classical]") {
  SECTION("drawn b_const ~ N(0, sigma^2) across sensors") {
    ClassicalSensorConfig cfg{};
    cfg.draw_const_bias = true;
    cfg.const_bias_sigma = 2e-3;
    constexpr int n = 4000;
    double s1 = 0.0, s2 = 0.0;
    for (int i = 0; i < n; ++i) {
      const ClassicalSensor s(cfg, kPeriod, 1, 1000 + static_cast<std::uint64_t>(i));
      s1 += s.const_bias();
      s2 += s.const_bias() * s.const_bias();
    }
    CHECK(std::abs(s1 / n) < 5.0 * 2e-3 / std::sqrt(n));
    CHECK(std::abs(s2 / n / 4e-6 - 1.0) < 5.0 * std::sqrt(2.0 / n));
  }
  SECTION("scale factor and quantisation") {
    ClassicalSensorConfig cfg{};
    cfg.white_sigma = 0.0;
    cfg.gm_sigma = 0.0;
    cfg.const_bias = 0.0;
    cfg.scale_factor = 1e-3;
    ClassicalSensor s(cfg, kPeriod, 1, 2);
    CHECK(s.sample(10.0).accel == Approx(10.01).epsilon(1e-15));
    cfg.quantisation = 0.25;
    ClassicalSensor q(cfg, kPeriod, 1, 2);
    CHECK(q.sample(1.1).accel == 1.0);    // 1.1011 -> 4 LSB
    CHECK(q.sample(-1.2).accel == -1.25); // -1.2012 -> -5 LSB
  }
  SECTION("saturation clips and flags") {
    ClassicalSensorConfig cfg{};
    ClassicalSensor s(cfg, kPeriod, 1, 2);
    const auto hi = s.sample(3000.0);
    CHECK(hi.accel == 2000.0);
    CHECK(hi.status == hal::classical_status::kSaturated);
    const auto lo = s.sample(-2500.0);
    CHECK(lo.accel == -2000.0);
    CHECK(lo.status == hal::classical_status::kSaturated);
    CHECK(s.sample(1999.0).status == 0);
  }
  CHECK(sim::one_minus_exp_neg(1e-9) == Approx(1e-9 - 5e-19).epsilon(1e-15));
  CHECK(sim::one_minus_exp_neg(0.3) == Approx(-std::expm1(-0.3)).epsilon(1e-15));
  CHECK(sim::one_minus_exp_neg(3.0) == Approx(-std::expm1(-3.0)).epsilon(1e-15));
}

TEST_CASE("atom: sigma_q choices and the forward model", "[sim][atom]") {
  sim::AtomSensorConfig cfg{};
  sim::AtomSensor formula(cfg, 1);
  // 1/(k_eff T^2 sqrt N) with k_eff = 4 pi / 780 nm, T = 1 ms, N = 1e4.
  CHECK(formula.sigma_q() == Approx(1.0 / (4 * kPi / 780e-9 * 1e-6 * 100.0)).epsilon(1e-12));
  CHECK(formula.sigma_q() == Approx(6.2e-4).margin(0.05e-4));
  cfg.noise.sigma_choice = core::SigmaChoice::Paper;
  sim::AtomSensor paper(cfg, 1);
  CHECK(paper.sigma_q() == 3.1e-4);
  CHECK(cfg.noise.detection_sigma == 0.01);
}

TEST_CASE("atom: noise models have the stated statistics", "[sim][atom]") {
  constexpr int n = 100'000;
  const double a_eff = 0.123;  // phase 1.98 rad: on the slope, away from the peaks
  hal::ShotReadout out[2]{};
  SECTION("acceleration (eq 3.2): a_sensed - a_eff ~ N(0, sigma_q^2), signal = forward(a_sensed)") {
    sim::AtomSensorConfig cfg{};
    sim::AtomSensor s(cfg, 5);
    double s1 = 0, s2 = 0;
    for (int i = 0; i < n; ++i) {
      sim::ShotTruth t{};
      s.measure(a_eff, t, out);
      const double d = t.ch[0].a_sensed - a_eff;
      s1 += d;
      s2 += d * d;
      REQUIRE(out[0].signal == s.model(0).signal(t.ch[0].a_sensed));
      REQUIRE(out[0].atoms == 10000.0);
    }
    const double sq = s.sigma_q();
    CHECK(std::abs(s1 / n) < 5.0 * sq / std::sqrt(n));
    CHECK(std::abs(s2 / n / (sq * sq) - 1.0) < 5.0 * std::sqrt(2.0 / n));
  }
  SECTION("projection: mean y, variance (1 - y^2)/N") {
    sim::AtomSensorConfig cfg{};
    cfg.noise.model = core::QuantumNoise::Projection;
    sim::AtomSensor s(cfg, 6);
    const double y = s.model(0).signal(a_eff);
    double s1 = 0, s2 = 0;
    for (int i = 0; i < n; ++i) {
      sim::ShotTruth t{};
      s.measure(a_eff, t, out);
      const double d = out[0].signal - y;
      REQUIRE(out[0].signal == 2.0 * static_cast<double>(t.ch[0].count) / 10000.0 - 1.0);
      s1 += d;
      s2 += d * d;
    }
    const double var = (1.0 - y * y) / 1e4;
    CHECK(std::abs(s1 / n) < 5.0 * std::sqrt(var / n));
    CHECK(std::abs(s2 / n / var - 1.0) < 5.0 * std::sqrt(2.0 / n));
  }
  SECTION("detection: additive N(0, sigma_det^2) on S/N, two independent channels") {
    sim::AtomSensorConfig cfg{};
    cfg.noise.model = core::QuantumNoise::Detection;
    cfg.atom.channels = 2;
    sim::AtomSensor s(cfg, 7);
    double s2[2] = {0, 0}, s01 = 0;
    for (int i = 0; i < n; ++i) {
      sim::ShotTruth t{};
      s.measure(a_eff, t, out);
      REQUIRE(t.channels == 2);
      REQUIRE(out[1].channel == 1);
      REQUIRE(t.ch[1].phase - t.ch[0].phase == Approx(kPi / 2).epsilon(1e-12));
      const double d0 = out[0].signal - t.ch[0].signal_clean, d1 = out[1].signal - t.ch[1].signal_clean;
      s2[0] += d0 * d0;
      s2[1] += d1 * d1;
      s01 += d0 * d1;
    }
    for (double v : s2) CHECK(std::abs(v / n / 1e-4 - 1.0) < 5.0 * std::sqrt(2.0 / n));
    CHECK(std::abs(s01 / n / 1e-4) < 5.0 / std::sqrt(n));
  }
}

TEST_CASE("atom: the true (s, n) is the inverse candidate nearest a_eff", "[sim][atom]") {
  // Brute force over both branches and n in [-40, 40] with core::AtomModel.
  const core::AtomModel m(780e-9, 1e-3, 0.7, 0.9, 0.05);
  sim::Xoshiro256pp g(3);
  for (int i = 0; i < 2000; ++i) {
    const double a_true = 20.0 * (g.uniform() - 0.5);
    const double signal = m.signal(a_true + 0.01 * g.gaussian());
    const core::FringeCandidate tf = sim::true_fringe(m, signal, a_true);
    const double th = m.theta(signal);
    double best = 1e9;
    for (int b : {1, -1}) {
      for (int n = -40; n <= 40; ++n) best = std::min(best, std::abs(m.accel(th, b, n) - a_true));
    }
    REQUIRE(std::abs(tf.accel - a_true) == Approx(best).margin(1e-12));
    REQUIRE(tf.accel == m.accel(th, tf.branch, tf.n));
  }
  // Noise-free, off the peaks: the candidate is a_true and (s, n) is
  // AtomModel::decompose_phase of the true phase.
  const core::AtomModel m0(780e-9, 1e-3, 0.0, 1.0, 0.0);
  for (int i = 0; i < 2000; ++i) {
    const double a_true = 200.0 * (g.uniform() - 0.5);
    const double phi = m0.phase(a_true);
    if (std::abs(std::cos(phi)) < 0.05) continue;
    const core::FringeCandidate tf = sim::true_fringe(m0, m0.signal(a_true), a_true);
    const core::FringeCandidate dp = core::AtomModel::decompose_phase(phi);
    REQUIRE(tf.accel == Approx(a_true).margin(1e-9));
    REQUIRE(tf.branch == dp.branch);
    REQUIRE(tf.n == dp.n);
  }
}
