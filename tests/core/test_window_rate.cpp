// The classical window at high rates (4 kHz): the cubic prediction's
// exactness and error bound, its error term, the ring's reach for a late
// readout, the group delay, determinism.
//
// Bound used below (docs/method.md, "Classical prediction over the shot
// window"): on segment [t_k, t_k+1] the cubic through t_k-1 .. t_k+2 misses
// a''''(xi)/24 prod_j (t - t_j), |prod_j| <= 9/16 h^4 on the middle segment
// of an even grid, and the weights g/T^2 are non-negative with integral 1, so
// |error| <= 9/384 max|a''''| h^4; for A sin(w t): max|a''''| = A w^4. A
// 50 Hz 5 m/s^2 tone at 4 kHz: 9/384 * 5 * (2 pi 50)^4 * (0.25e-3)^4 =
// 4.5e-6 m/s^2, 0.007 sigma_q (6.2e-4).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/core/prior_error.hpp"
#include "recording_sink.hpp"
#include "rng.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::TimeNs;

namespace {

constexpr TimeNs kT = 1'000'000;
constexpr TimeNs kTwoT = 2 * kT;
constexpr TimeNs kMaxGap = 100'000'000;
constexpr TimeNs kH4k = 250'000;  // 4 kHz
constexpr double kSigmaQ = 6.2e-4;

// (1/T^2) int_0^2T g(tau) p(u0 + tau) dtau for p(u) = sum c_i u^i (u in s),
// by 3-point Gauss-Legendre on each half in long double (exact to degree 5).
double cubic_truth(const double (&c)[4], long double u0) {
  using LD = long double;
  const LD T = 1e-3L;
  const LD node = std::sqrt(static_cast<LD>(0.6));
  const LD wq[3] = {5.0L / 9, 8.0L / 9, 5.0L / 9};
  LD sum = 0;
  for (int half = 0; half < 2; ++half) {
    const LD m = half == 0 ? T / 2 : 3 * T / 2;
    const LD x[3] = {m - node * T / 2, m, m + node * T / 2};
    for (int q = 0; q < 3; ++q) {
      const LD tau = x[q], g = tau <= T ? tau : 2 * T - tau, u = u0 + tau;
      const LD c0 = static_cast<LD>(c[0]), c1 = static_cast<LD>(c[1]), c2 = static_cast<LD>(c[2]), c3 = static_cast<LD>(c[3]);
      const LD p = c0 + u * (c1 + u * (c2 + u * c3));
      sum += wq[q] * (T / 2) * g * p;
    }
  }
  return static_cast<double>(sum / (T * T));
}

struct Tone {
  double A, f, phase;
  double at(TimeNs t) const { return A * std::sin(2.0 * kPi * f * static_cast<double>(t) * 1e-9 + phase); }
  // The triangle's transfer function is sinc^2(w T / 2).
  double window(TimeNs t0) const {
    const double x = kPi * f * 1e-3;
    const double s = std::sin(x) / x;
    return at(t0 + kT) * s * s;
  }
};

ClassicalRing tone_ring(const Tone& tone, TimeNs start, TimeNs h, int n, TimeNs stamp_shift = 0) {
  ClassicalRing r;
  for (int k = 0; k < n; ++k) {
    const TimeNs t = start + k * h;
    r.push({t + stamp_shift, tone.at(t), true});
  }
  return r;
}

}  // namespace

TEST_CASE("the cubic window prediction is exact for cubic acceleration on any sample spacing", "[window][rate]") {
  Rng rng(131);
  for (int trial = 0; trial < 300; ++trial) {
    const double c[4] = {rng.uniform(-100.0, 100.0), rng.uniform(-1e3, 1e3), rng.uniform(-1e5, 1e5),
                         rng.uniform(-1e7, 1e7)};
    // 4 kHz with jitter, or any spacing from 0.1 to 1.5 ms.
    const bool grid = trial % 2 == 0;
    ClassicalRing ring;
    const TimeNs start = 2'000'000'000;
    TimeNs t = start;
    for (int k = 0; k < 80; ++k) {
      const double u = static_cast<double>(t - start) * 1e-9;
      ring.push({t, c[0] + u * (c[1] + u * (c[2] + u * c[3])), true});
      t += grid ? kH4k + rng.integer(-20'000, 20'000) : rng.integer(100'000, 1'500'000);
    }
    const TimeNs t0 = ring.at(3).t + rng.integer(0, ring.at(40).t - ring.at(3).t);
    const WindowPrediction p = ring.predict_window(t0, kTwoT, kMaxGap, WindowOrder::Cubic);
    REQUIRE(p.ok);
    REQUIRE(p.order == WindowOrder::Cubic);
    const double truth = cubic_truth(c, static_cast<long double>(t0 - start) * 1e-9L);
    INFO("trial " << trial << " truth " << truth);
    // Rounding: values up to ~1e3 m/s^2, weights summing to 1 over <= 24 samples.
    CHECK(p.accel == Approx(truth).margin(1e-9));
    // The linear order is not exact for a cubic (so the check above can fail).
    if (c[3] > 5e6 && grid) {
      const WindowPrediction l = ring.predict_window(t0, kTwoT, kMaxGap, WindowOrder::Linear);
      CHECK(std::fabs(l.accel - truth) > 1e-7);
    }
  }
}

TEST_CASE("at 4 kHz the cubic prediction of a 50 Hz 5 m/s^2 tone is within its bound, far below sigma_q", "[window][rate]") {
  const double w = 2.0 * kPi * 50.0;
  const double h = 0.25e-3;
  const double bound = 9.0 / 384.0 * 5.0 * w * w * w * w * h * h * h * h;  // 4.5e-6
  REQUIRE(bound < 0.01 * kSigmaQ);
  Rng rng(132);
  double max_err = 0.0, max_lin = 0.0, sum_sq = 0.0;
  int n = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Tone tone{5.0, 50.0, rng.uniform(0.0, 2.0 * kPi)};
    const TimeNs start = 1'000'000'000;
    const ClassicalRing ring = tone_ring(tone, start, kH4k, 120);
    const TimeNs t0 = start + 40 * kH4k + rng.integer(0, kH4k);
    const WindowPrediction p = ring.predict_window(t0, kTwoT, kMaxGap, WindowOrder::Cubic);
    REQUIRE(p.ok);
    const double err = p.accel - tone.window(t0);
    max_err = std::max(max_err, std::fabs(err));
    sum_sq += err * err;
    ++n;
    const WindowPrediction l = ring.predict_window(t0, kTwoT, kMaxGap, WindowOrder::Linear);
    max_lin = std::max(max_lin, std::fabs(l.accel - tone.window(t0)));

    // The error term is honest for it: noise-free samples, so the fourth
    // differences are the tone's a'''' (times sinc^4(w h / 2) = 0.998) and the
    // term is 2 (lever / 24)^2 mean(d4^2), about twice err^2.
    PriorErrorInputs in;
    const PriorErrorTerms e = window_error(ring, p, in);
    INFO("trial " << trial << " err " << err << " unresolved " << e.unresolved);
    CHECK(e.unresolved >= err * err);
    CHECK(e.unresolved <= 4.0 * bound * bound);
  }
  INFO("max cubic error " << max_err << " rms " << std::sqrt(sum_sq / n) << " max linear error " << max_lin);
  CHECK(max_err <= bound);
  // The dense-window mean: 11/720 a'''' h^4 (2.9e-6 amplitude, 2.1e-6 RMS).
  CHECK(std::sqrt(sum_sq / n) == Approx(11.0 / 720.0 * 5.0 * w * w * w * w * h * h * h * h / std::sqrt(2.0)).epsilon(0.1));
  // Linear interpolation misses a'' h^2 / 12 = 2.5e-3 here: 4 sigma_q.
  CHECK(max_lin > 2.0 * kSigmaQ);
}

TEST_CASE("window_order picks cubic once a sample period is at most T, in qfusion mode only", "[window][rate]") {
  EngineConfig c;
  c.classical.rate_hz = 200.0;
  CHECK(window_order(c) == WindowOrder::Linear);
  c.classical.rate_hz = 999.0;
  CHECK(window_order(c) == WindowOrder::Linear);
  c.classical.rate_hz = 1000.0;
  CHECK(window_order(c) == WindowOrder::Cubic);
  c.classical.rate_hz = 4000.0;
  CHECK(window_order(c) == WindowOrder::Cubic);
  EngineConfig p = paper_config();
  p.classical.rate_hz = 4000.0;
  CHECK(window_order(p) == WindowOrder::Linear);
}
