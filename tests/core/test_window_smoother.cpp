// The window smoother (window_smoother.hpp) and the dynamics estimate that
// feeds it (dynamics_estimate.hpp): the smoother equals the batch
// least-squares estimate of its model, its variance is honest on the model,
// it refuses what the model does not explain, and q is learnt.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "qfusion/core/dynamics_estimate.hpp"
#include "qfusion/core/window_smoother.hpp"
#include "rng.hpp"

using namespace qfusion::core;
using qfusion::testsupport::Rng;
using TimeNs = qfusion::hal::TimeNs;

namespace {

constexpr double kRate = 200.0;
constexpr TimeNs kH = 5'000'000;
constexpr double kSigma = 1.4e-3;
constexpr double kT = 1e-3;

WindowSmoother make_smoother(double q) {
  WindowSmoother s;
  s.configure(kRate, kSigma * kSigma, 0.05, kT, 0.1);
  s.set_q(q);
  return s;
}

void push(ClassicalRing& ring, WindowSmoother& sm, TimeNs t, double y, bool valid = true) {
  BufferedSample b{};
  b.t = t;
  b.accel = y;
  b.valid = valid;
  sm.forward(b);
  ring.push(b);
}

// Exact integrated random walk: a' = j, j' = white of density q.
struct Irw {
  double a = 0.0, j = 0.0;
  void step(double dt, double q, Rng& rng) {
    const double q11 = q * dt * dt * dt / 3.0, q12 = q * dt * dt / 2.0, q22 = q * dt;
    const double l11 = std::sqrt(q11), l21 = q12 / l11, l22 = std::sqrt(q22 - l21 * l21);
    const double z1 = rng.normal(), z2 = rng.normal();
    a += j * dt + l11 * z1;
    j += l21 * z1 + l22 * z2;
  }
};

}  // namespace

TEST_CASE("the window smoother equals the batch least-squares estimate of its model", "[smoother]") {
  // For y_k = a(t_k) + w_k with a an integrated random walk and no prior on
  // [a, j] at the centre, the posterior mean is generalised least squares:
  //   a(t_c + s) = a + j s + e(s), cov(e(s), e(u)) = q m^2 (3 M - m) / 6 on
  //   one side of the centre (m, M the smaller and larger of |s|, |u|), 0
  //   across it; y = H [a, j] + e + w, x^ = (H' S^-1 H)^-1 H' S^-1 y.
  // The smoother's forward filter runs with steady-state gains from a
  // restart; 4 times its convergence length of past samples make the two
  // equal to far below the tolerance (the weights of older samples decay
  // geometrically).
  const double q = 1.0;
  WindowSmoother sm = make_smoother(q);
  Rng rng(7);
  ClassicalRing ring;
  const int past = 160, after = static_cast<int>(sm.span_samples());
  std::vector<double> ys;
  for (int k = 0; k < past + after; ++k) {
    const double y = 0.3 + 0.02 * std::sin(0.05 * k) + kSigma * rng.normal();
    ys.push_back(y);
    push(ring, sm, static_cast<TimeNs>(k) * kH, y);
  }
  for (const TimeNs phase : {TimeNs{1'300'000}, TimeNs{2'500'000}, TimeNs{4'900'000}}) {
    const TimeNs t_mid = static_cast<TimeNs>(past - 1) * kH + phase;
    const SmoothedWindow w = sm.predict(ring, t_mid);
    REQUIRE(w.ok);
    const int n = past + after;
    Eigen::MatrixXd H(n, 2), S(n, n);
    Eigen::VectorXd y(n);
    for (int k = 0; k < n; ++k) {
      const double s = static_cast<double>(static_cast<TimeNs>(k) * kH - t_mid) * 1e-9;
      H(k, 0) = 1.0;
      H(k, 1) = s;
      y(k) = ys[static_cast<std::size_t>(k)];
      for (int l = 0; l < n; ++l) {
        const double u = static_cast<double>(static_cast<TimeNs>(l) * kH - t_mid) * 1e-9;
        double c = 0.0;
        if (s * u > 0.0) {
          const double m = std::min(std::fabs(s), std::fabs(u)), M = std::max(std::fabs(s), std::fabs(u));
          c = q * m * m * (3.0 * M - m) / 6.0;
        }
        S(k, l) = c + (k == l ? kSigma * kSigma : 0.0);
      }
    }
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
    const Eigen::Matrix2d info = H.transpose() * ldlt.solve(H);
    const Eigen::Vector2d x = info.ldlt().solve(H.transpose() * ldlt.solve(y));
    const double var = info.inverse()(0, 0) + q * kT * kT * kT / 126.0;
    INFO("phase " << phase << " ns: smoother " << w.accel << " batch " << x(0) << " var " << w.var << " / " << var);
    CHECK(std::fabs(w.accel - x(0)) < 1e-4 * std::sqrt(var));
    CHECK(std::fabs(w.var - var) < 1e-6 * var);
  }
}

TEST_CASE("the window smoother's variance is honest on its model", "[smoother]") {
  // Windows 1 s apart on an exact integrated random walk (q = 1, the paper's
  // scenario near 10 ms) plus white noise: z = (a^ - a(t_c)) / sigma has
  // unit variance if var is right. n = 1500 windows: mean z^2 has sd
  // sqrt(2 / n) = 0.037; the bounds are 4 sd. The sigma is about 0.45
  // sigma_c (the Wiener limit, docs/method.md), so a variance off by 15 %
  // fails.
  const double q = 1.0;
  WindowSmoother sm = make_smoother(q);
  Rng rng(11);
  ClassicalRing ring;
  Irw truth;
  truth.a = 0.5;
  const TimeNs phase = 2'300'000;
  const int per_window = 200, windows = 1500;
  double sum_z2 = 0.0, sum_var = 0.0;
  int used = 0;
  TimeNs t = 0;
  for (int w = 0; w < windows; ++w) {
    double a_mid = 0.0;
    TimeNs t_mid = 0;
    for (int k = 0; k < per_window; ++k) {
      if (k == per_window / 2) {
        // The truth at the centre, then on to the next sample.
        truth.step(static_cast<double>(phase) * 1e-9, q, rng);
        a_mid = truth.a;
        t_mid = t + phase;
        truth.step(static_cast<double>(kH - phase) * 1e-9, q, rng);
      } else if (t > 0) {
        truth.step(static_cast<double>(kH) * 1e-9, q, rng);
      }
      t += kH;
      push(ring, sm, t, truth.a + kSigma * rng.normal());
    }
    // t_mid lies a sample before the half-way sample: found with 99 after.
    const SmoothedWindow sw = sm.predict(ring, t_mid);
    if (!sw.ok) continue;
    const double e = sw.accel - a_mid;
    sum_z2 += e * e / sw.var;
    sum_var += sw.var;
    ++used;
  }
  REQUIRE(used >= windows - 2);
  const double mean_z2 = sum_z2 / used;
  INFO("mean z^2 " << mean_z2 << ", rms sigma " << std::sqrt(sum_var / used));
  const double sd = std::sqrt(2.0 / used);
  CHECK(mean_z2 > 1.0 - 4.0 * sd);
  CHECK(mean_z2 < 1.0 + 4.0 * sd);
}

TEST_CASE("the window smoother refuses what its model does not explain", "[smoother]") {
  WindowSmoother sm = make_smoother(1.0);
  const TimeNs t_mid = 100 * kH + 2'000'000;
  SECTION("a tone far above the model's dynamics") {
    // 30 Hz, 0.05 m/s^2: a'' = 1.8e3 m/s^4, innovations ~100 sigma_c.
    ClassicalRing ring;
    for (int k = 0; k < 200; ++k) push(ring, sm, k * kH, 0.05 * std::sin(2.0 * M_PI * 30.0 * k * 5e-3));
    CHECK_FALSE(sm.predict(ring, t_mid).ok);
  }
  SECTION("a lost sample in the span") {
    ClassicalRing ring;
    for (int k = 0; k < 200; ++k) {
      if (k != 103) push(ring, sm, k * kH, 0.1);
    }
    CHECK_FALSE(sm.predict(ring, t_mid).ok);
    CHECK(sm.predict(ring, t_mid + 30 * kH).ok);  // far enough after it
  }
  SECTION("an invalid sample restarts the forward filter") {
    ClassicalRing ring;
    for (int k = 0; k < 200; ++k) push(ring, sm, k * kH, 0.1, k != 90);
    CHECK_FALSE(sm.predict(ring, t_mid).ok);
  }
  SECTION("not enough samples after the centre") {
    ClassicalRing ring;
    for (int k = 0; k < 105; ++k) push(ring, sm, k * kH, 0.1);
    CHECK_FALSE(sm.predict(ring, t_mid).ok);
  }
  SECTION("no q yet") {
    WindowSmoother none;
    none.configure(kRate, kSigma * kSigma, 0.05, kT, 0.1);
    ClassicalRing ring;
    for (int k = 0; k < 200; ++k) push(ring, none, k * kH, 0.1);
    CHECK_FALSE(none.predict(ring, t_mid).ok);
  }
}

TEST_CASE("the dynamics estimate learns q of an integrated random walk", "[smoother]") {
  // The cumulative mean over the warm-up (256 differences of 0.1 s block
  // means) on an exact walk, q = 1: each block gives
  // (D^2 - 6 sigma^2 / L) / (0.55 tau^3) with mean q and the relative sd of
  // a chi-square with one degree, sqrt 2; neighbouring differences share
  // two of their three blocks (correlation of D 13/60 / 11/20 = 0.39, of
  // D^2 0.155; two apart 0.015), so the mean of n = 256 has a relative sd
  // of sqrt(2 (1 + 2 * 0.155) / 256) = 0.10; the mean of 8 independent
  // estimators 0.036. Bounds: 4 sd, so a factor off by 15 % fails.
  const double q = 1.0;
  const int estimators = 8;
  double sum = 0.0;
  for (int e = 0; e < estimators; ++e) {
    DynamicsEstimate est;
    est.configure(kRate, kSigma * kSigma, 0.1, 0.1);
    Rng rng(3 + static_cast<std::uint64_t>(e));
    Irw truth;
    BufferedSample b{};
    int samples = 0;
    while (est.state().blocks < DynamicsEstimate::kWarmup) {
      truth.step(5e-3, q, rng);
      b.t += kH;
      b.accel = truth.a + kSigma * rng.normal();
      est.add(b);
      REQUIRE(++samples < 100000);
    }
    REQUIRE(est.ready());
    sum += est.q();
  }
  const double mean = sum / estimators;
  INFO("mean q^ = " << mean);
  const double sd = 0.10 / std::sqrt(static_cast<double>(estimators));
  CHECK(mean > q * (1.0 - 4.0 * sd));
  CHECK(mean < q * (1.0 + 4.0 * sd));
}

TEST_CASE("the dynamics estimate starts its blocks again after an invalid sample or a gap", "[smoother]") {
  DynamicsEstimate est;
  est.configure(kRate, kSigma * kSigma, 0.1, 0.1);
  BufferedSample b{};
  for (int k = 0; k < 50; ++k) {
    b.t += kH;
    est.add(b);
  }
  CHECK(est.state().means == 2);
  b.valid = false;
  b.t += kH;
  est.add(b);
  CHECK(est.state().means == 0);
  CHECK(est.state().count == 0);
  b.valid = true;
  for (int k = 0; k < 50; ++k) {
    b.t += kH;
    est.add(b);
  }
  CHECK(est.state().means == 2);
  b.t += 200'000'000;  // 0.2 s: more than max_gap
  est.add(b);
  CHECK(est.state().means == 0);
  CHECK(est.state().count == 1);
}

TEST_CASE("smoother_q rounds up to a level above the floor and keeps it within the hysteresis", "[smoother]") {
  const double floor_q = 1e-3;
  CHECK(smoother_q(-5.0, 0.0, floor_q) == floor_q);
  const double lvl = smoother_q(1.0, 0.0, floor_q);
  CHECK(lvl >= 1.25);
  CHECK(lvl < 1.25 * 1.19);
  CHECK(smoother_q(1.1, lvl, floor_q) == lvl);      // still within 1.5x of what is needed
  CHECK(smoother_q(0.5, lvl, floor_q) < lvl);       // far below: a lower level
  CHECK(smoother_q(2.0, lvl, floor_q) > 2.0 * 1.25 - 1e-12);
}
