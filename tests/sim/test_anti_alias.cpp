// The classical sensor's anti-aliasing low-pass: its gain and group delay,
// and the sampled sensor's view of tones, of the slow Gauss-Markov process
// and of the sled's ramps through it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "qfusion/sim/anti_alias.hpp"
#include "qfusion/sim/profiles.hpp"
#include "qfusion/sim/scenario.hpp"
#include "qfusion/sim/truth.hpp"

using namespace qfusion;
using sim::AntiAliasConfig;
using sim::AntiAliasFilter;
using sim::AntiAliasKind;

namespace {

constexpr double kPi = 3.14159265358979323846;

AntiAliasConfig butterworth(int order, double fraction) { return AntiAliasConfig{AntiAliasKind::Butterworth, order, fraction}; }

double phase_of(const sim::AntiAliasGain& g) { return std::atan2(g.im, g.re); }

}  // namespace

TEST_CASE("anti-alias: off is exactly unit gain and no delay", "[sim][classical][anti-alias]") {
  const AntiAliasFilter f(AntiAliasConfig{}, 200.0);
  CHECK_FALSE(f.on());
  CHECK(f.gain(50.0).re == 1.0);
  CHECK(f.gain(50.0).im == 0.0);
  CHECK(f.group_delay_s() == 0.0);
}

TEST_CASE("anti-alias: Butterworth gain, phase and group delay against the closed forms", "[sim][classical][anti-alias]") {
  for (int n = 1; n <= 4; ++n) {
    const AntiAliasFilter f(butterworth(n, 0.25), 1000.0);
    REQUIRE(f.on());
    CHECK(f.cutoff_hz() == 250.0);
    for (double fr : {0.0, 10.0, 50.0, 250.0, 499.0, 2000.0}) {
      const double x = fr / 250.0;
      // |H|^2 = 1 / (1 + x^2n) for every order (the Butterworth definition).
      CHECK(f.gain(fr).amplitude() == Approx(1.0 / std::sqrt(1.0 + std::pow(x, 2 * n))).epsilon(1e-12));
    }
    // tau_g = 1 / (w_c sin(pi / 2n)), and -d phase / d w at 0 by a central
    // difference at +-0.01 Hz (the phase is odd: its error is O(f^3), 1e-12).
    const double wc = 2.0 * kPi * 250.0;
    CHECK(f.group_delay_s() == Approx(1.0 / (wc * std::sin(kPi / (2.0 * n)))).epsilon(1e-12));
    const double df = 0.01;
    const double tau_num = -(phase_of(f.gain(df)) - phase_of(f.gain(-df))) / (2.0 * 2.0 * kPi * df);
    CHECK(tau_num == Approx(f.group_delay_s()).epsilon(1e-8));
  }
  // Order 2: H = 1 / (1 - x^2 + i sqrt2 x): -90 degrees at the cutoff, the
  // phase -atan2(sqrt2 x, 1 - x^2) elsewhere.
  const AntiAliasFilter f2(butterworth(2, 0.25), 200.0);
  CHECK(phase_of(f2.gain(50.0)) == Approx(-kPi / 2.0).epsilon(1e-12));
  const double x = 37.0 / 50.0;
  CHECK(phase_of(f2.gain(37.0)) == Approx(-std::atan2(std::sqrt(2.0) * x, 1.0 - x * x)).epsilon(1e-12));
}

TEST_CASE("anti-alias: configs outside order 1 to 4 or a cutoff above half the rate are refused", "[sim][classical][anti-alias]") {
  CHECK(sim::anti_alias_error(butterworth(2, 0.25)) == nullptr);
  CHECK(sim::anti_alias_error(butterworth(0, 0.25)) != nullptr);
  CHECK(sim::anti_alias_error(butterworth(5, 0.25)) != nullptr);
  CHECK(sim::anti_alias_error(butterworth(2, 0.0)) != nullptr);
  CHECK(sim::anti_alias_error(butterworth(2, 0.51)) != nullptr);
  sim::ScenarioConfig sc{};
  sc.classical.anti_alias = butterworth(7, 0.25);
  const sim::ScenarioError e = sim::validate(sc);
  CHECK_FALSE(e.ok);
  CHECK(std::string(e.field) == "classical.anti_alias");
}

namespace {

// A scenario whose classical readings are the filtered truth plus white
// noise only (no bias, no scale factor), on a vibration profile of one tone
// over a flat base.
sim::ScenarioConfig tone_scenario(double duration_s, const AntiAliasConfig& aa) {
  sim::ScenarioConfig sc{};
  sc.duration_s = duration_s;
  sc.truth.sigma_a = 0.0;
  sc.classical.const_bias = 0.0;
  sc.classical.gm_sigma = 0.0;
  sc.classical.anti_alias = aa;
  return sc;
}

std::unique_ptr<sim::Scenario> make_tone_run(const sim::ScenarioConfig& sc, double f_hz, double amp, double phase) {
  auto base = std::make_unique<sim::GaussMarkovTruth>(sc.truth, sc.t_start_ns, 7,
                                                      static_cast<hal::TimeNs>(std::llround(1e9 / sc.classical.rate_hz)));
  auto truth = std::make_unique<sim::VibrationTruth>(std::move(base), std::vector<sim::Tone>{{amp, f_hz, phase}});
  return std::make_unique<sim::Scenario>(sc, std::move(truth));
}

}  // namespace

TEST_CASE("anti-alias: a tone through the sampled sensor has the amplitude and phase of H(f)", "[sim][classical][anti-alias]") {
  // The readings y_k = A |H| sin(w t_k + phi + arg H) + w_k are fitted with
  // c + s sin(w t_k + phi) + k cos(w t_k + phi) by least squares. With N
  // samples of white noise sigma the fitted s and k have sigma sqrt(2 / N)
  // each (N = 20000 below: 1.4e-3 * 0.01 = 1.4e-5 m/s^2 at 200 Hz, scaled by
  // sqrt(rate / 200) at the higher rates), so amplitude and phase (in
  // A |H| units) are good to sigma sqrt(2/N) / (A |H|); the tolerance is 6
  // of those. An ideal sampler (filter off) would show |H| = 1, 0 phase.
  struct Case {
    double rate, f;
  };
  for (const Case& c : {Case{200.0, 50.0}, Case{200.0, 37.0}, Case{1000.0, 300.0}, Case{4000.0, 45.0}}) {
    const double A = 2.0, phi = 0.7;
    constexpr int kN = 20000;
    sim::ScenarioConfig sc = tone_scenario((kN - 1) / c.rate, butterworth(2, 0.25));
    sim::set_classical_rate(sc.classical, c.rate);  // (from 200 Hz: the same sensor)
    auto run = make_tone_run(sc, c.f, A, phi);
    const AntiAliasFilter f(sc.classical.anti_alias, c.rate);
    // Normal equations of the 3-parameter fit.
    double M[3][3] = {}, b[3] = {};
    int n = 0;
    hal::InputEvent ev{};
    while (run->next(ev)) {
      if (ev.kind != hal::InputEvent::Kind::Classical) continue;
      const double t = static_cast<double>(ev.classical.t) * 1e-9;
      const double ph = 2.0 * kPi * c.f * t + phi;
      const double r[3] = {1.0, std::sin(ph), std::cos(ph)};
      for (int i = 0; i < 3; ++i) {
        b[i] += r[i] * ev.classical.accel;
        for (int j = 0; j < 3; ++j) M[i][j] += r[i] * r[j];
      }
      ++n;
    }
    REQUIRE(n == kN);
    // Solve by Cramer's rule (3x3).
    auto det3 = [](double m[3][3]) {
      return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
             m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    const double D = det3(M);
    double x[3];
    for (int k = 0; k < 3; ++k) {
      double Mk[3][3];
      for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) Mk[i][j] = j == k ? b[i] : M[i][j];
      x[k] = det3(Mk) / D;
    }
    const sim::AntiAliasGain H = f.gain(c.f);
    const double amp = std::hypot(x[1], x[2]);
    const double phase = std::atan2(x[2], x[1]);
    const double sd = sc.classical.white_sigma * std::sqrt(2.0 / kN);
    INFO("rate " << c.rate << " Hz, tone " << c.f << " Hz: |H| " << H.amplitude() << " fitted " << amp / A);
    CHECK(std::abs(amp - A * H.amplitude()) < 6.0 * sd);
    CHECK(std::abs(phase - phase_of(H)) < 6.0 * sd / (A * H.amplitude()));
  }
}

TEST_CASE("anti-alias: the slow Gauss-Markov truth is seen delayed by the group delay", "[sim][classical][anti-alias]") {
  // The sensed value is a(t) - tau da/dt. Against the same realisation's
  // a(t - tau) its error is -int_{t-tau}^t (j(t) - j(s)) ds, whose variance
  // is q tau^3 / 3 (the jerk is driven by white noise of intensity
  // q = 4 w^3 sigma_a^2; the drift adds O(tau^2 w^2 sigma_a), 7 % in sigma,
  // 0.5 % in variance here). Points t_k 5 ms apart: the intervals
  // [t_k - tau, t_k] are disjoint and the errors independent, so the mean
  // square over N = 20000 has a relative sigma sqrt(2 / N) = 1 %: within
  // [0.93, 1.07] of q tau^3 / 3 at 6 sigma plus the drift's bias.
  sim::GaussMarkovTruthConfig cfg{};
  cfg.sigma_a = 1.0;
  cfg.corner_hz = 0.1;
  sim::GaussMarkovTruth truth(cfg, 0, 99, 5'000'000);
  const AntiAliasFilter f(butterworth(2, 0.25), 200.0);
  truth.set_sensor_filter(f);
  const double tau = f.group_delay_s();
  const auto tau_ns = static_cast<hal::TimeNs>(std::llround(tau * 1e9));
  constexpr int kN = 20000;
  std::vector<hal::TimeNs> times;
  for (int k = 1; k <= kN; ++k) {
    times.push_back(k * 5'000'000LL - tau_ns);
    times.push_back(k * 5'000'000LL);
  }
  std::vector<sim::TruthPoint> out(times.size());
  truth.advance(times, out);
  double ms = 0.0;
  for (int k = 0; k < kN; ++k) {
    const double e = out[2 * k + 1].a_sensed - out[2 * k].a;
    ms += e * e;
  }
  ms /= kN;
  const double w = 2.0 * kPi * cfg.corner_hz;
  const double q = 4.0 * w * w * w * cfg.sigma_a * cfg.sigma_a;
  const double expected = q * tau * tau * tau / 3.0;
  INFO("ms " << ms << " expected " << expected);
  CHECK(ms / expected > 0.93);
  CHECK(ms / expected < 1.07);
}

TEST_CASE("anti-alias: the sled's ramps are seen exactly delayed by the group delay", "[sim][classical][anti-alias]") {
  sim::GaussMarkovTruthConfig flat{};
  flat.sigma_a = 0.0;
  auto base = std::make_unique<sim::GaussMarkovTruth>(flat, 0, 1, 1'000'000);
  sim::SledTruth sled(std::move(base), sim::SledConfig{}, 60.0, 5);
  const AntiAliasFilter f(butterworth(2, 0.25), 1000.0);
  sled.set_sensor_filter(f);
  std::vector<hal::TimeNs> times;
  for (hal::TimeNs t = 0; t <= 60'000'000'000LL; t += 1'000'000) times.push_back(t);
  std::vector<sim::TruthPoint> out(times.size());
  sled.advance(times, out);
  double worst = 0.0;
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double td = static_cast<double>(times[i]) * 1e-9 - f.group_delay_s();
    // added() at the delayed time, in ns rounded down: the ramp's slope
    // (100 m/s^3) times 1 ns bounds the difference.
    const double expect = td < 0.0 ? 0.0 : sled.added(static_cast<hal::TimeNs>(td * 1e9)).a;
    worst = std::max(worst, std::abs(out[i].a_sensed - expect));
  }
  CHECK(worst < 100.0 * 1e-9 + 1e-12);
}
