// Seeded RNG: reference bits, determinism, moments, stream independence.
//
// Tolerances: every statistical check allows 5 standard errors of the
// estimator, computed from the sample size in the comment next to it. For a
// Gaussian-distributed estimator that is a false-alarm probability of ~6e-7
// per check; the seeds are fixed, so a pass is also reproducible.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

#include "qfusion/sim/rng.hpp"
#include "stats.hpp"

using qfusion::sim::derive_seed;
using qfusion::sim::make_stream;
using qfusion::sim::Stream;
using qfusion::sim::Xoshiro256pp;

TEST_CASE("splitmix64 and xoshiro256++ match the reference implementations", "[sim][rng]") {
  // splitmix64 from state 0: the published first output.
  std::uint64_t st = 0;
  CHECK(qfusion::sim::splitmix64(st) == 0xe220a8397b1dcdafull);
  // xoshiro256++ seeded by four splitmix64 outputs (values from an independent
  // Python transcription of the reference C code).
  Xoshiro256pp g0(0);
  CHECK(g0.next() == 0x53175d61490b23dfull);
  CHECK(g0.next() == 0x61da6f3dc380d507ull);
  CHECK(g0.next() == 0x5c0fdf91ec9a7bfcull);
  CHECK(g0.next() == 0x02eebf8c3bbe5e1aull);
  Xoshiro256pp g1(12345);
  CHECK(g1.next() == 0x8d948a82def8a568ull);
  CHECK(g1.next() == 0x3477f953796702a0ull);
  CHECK(g1.next() == 0x15caa2fce6db8d69ull);
  CHECK(g1.next() == 0x2cef8853c20c6dd0ull);
}

TEST_CASE("same seed gives the same uniforms and Gaussians, reseed restarts", "[sim][rng]") {
  Xoshiro256pp a(42), b(42);
  for (int i = 0; i < 1000; ++i) {
    REQUIRE(a.uniform() == b.uniform());
    REQUIRE(a.gaussian() == b.gaussian());
  }
  Xoshiro256pp c(42);
  const double first = c.gaussian();
  c.gaussian();
  c.gaussian();  // leaves a spare pending
  c.reseed(42);
  CHECK(c.gaussian() == first);  // the spare is dropped by reseed
  Xoshiro256pp d(43);
  Xoshiro256pp e(42);
  int same = 0;
  for (int i = 0; i < 100; ++i) same += d.next() == e.next() ? 1 : 0;
  CHECK(same == 0);
}

TEST_CASE("uniform doubles: 53-bit grid on the unit interval, mean and variance", "[sim][rng]") {
  Xoshiro256pp g(7);
  constexpr int n = 1'000'000;
  double sum = 0.0, sum2 = 0.0, mn = 1.0, mx = 0.0;
  bool on_grid = true;
  for (int i = 0; i < n; ++i) {
    const double u = g.uniform();
    on_grid = on_grid && std::ldexp(u, 53) == std::floor(std::ldexp(u, 53));
    sum += u;
    sum2 += u * u;
    mn = std::min(mn, u);
    mx = std::max(mx, u);
  }
  CHECK(on_grid);
  CHECK(mn >= 0.0);
  CHECK(mx < 1.0);
  const double mean = sum / n;
  const double var = sum2 / n - mean * mean;
  // U(0,1): mean 1/2, var 1/12. SE(mean) = sqrt(1/12 / n) = 2.89e-4.
  // SE(var) = sqrt((mu4 - sigma^4)/n) with mu4 = 1/80, sigma^4 = 1/144, so
  // mu4 - sigma^4 = 1/180 and SE = sqrt(1/180 / n) = 7.45e-5.
  CHECK(std::abs(mean - 0.5) < 5.0 * std::sqrt(1.0 / 12.0 / n));
  CHECK(std::abs(var - 1.0 / 12.0) < 5.0 * std::sqrt(1.0 / 180.0 / n));
  Xoshiro256pp h(7);
  for (int i = 0; i < 1000; ++i) REQUIRE(h.uniform_pos() > 0.0);
}

TEST_CASE("Gaussian deviates (ziggurat and polar): mean, variance, kurtosis, tails", "[sim][rng]") {
  const bool polar = GENERATE(false, true);
  INFO((polar ? "polar" : "ziggurat"));
  Xoshiro256pp g(2024);
  constexpr int n = 1'000'000;
  double s1 = 0.0, s2 = 0.0, s4 = 0.0;
  int tail = 0;
  for (int i = 0; i < n; ++i) {
    const double z = polar ? g.gaussian_polar() : g.gaussian();
    s1 += z;
    s2 += z * z;
    s4 += z * z * z * z;
    tail += std::abs(z) > 2.0 ? 1 : 0;
  }
  const double mean = s1 / n;
  const double m2 = s2 / n;
  const double m4 = s4 / n;
  // SE(mean) = 1/sqrt(n) = 1e-3. SE(E z^2) = sqrt((E z^4 - 1)/n) = sqrt(2/n).
  // SE(E z^4) = sqrt((E z^8 - 9)/n) = sqrt(96/n) (E z^8 = 105).
  CHECK(std::abs(mean) < 5.0 / std::sqrt(n));
  CHECK(std::abs(m2 - 1.0) < 5.0 * std::sqrt(2.0 / n));
  CHECK(std::abs(m4 - 3.0) < 5.0 * std::sqrt(96.0 / n));
  // P(|z| > 2) = 0.0455003; SE = sqrt(p (1-p) / n).
  const double p = 0.04550026389635842;
  CHECK(std::abs(static_cast<double>(tail) / n - p) < 5.0 * std::sqrt(p * (1 - p) / n));
}

TEST_CASE("ziggurat: layer tables, CDF by chi-square, the tail beyond r", "[sim][rng]") {
  const auto& zt = qfusion::sim::ziggurat_tables();
  constexpr int L = qfusion::sim::ZigguratTables::kLayers;
  const double v = qfusion::sim::ZigguratTables::kV;
  // Every layer i >= 1 has area x[i] (f[i+1] - f[i]) = v; the base strip
  // x[0] f(r) = v; the top layer closes at x[L] = 0 to within the rounding
  // of the recursion (Marsaglia & Tsang's r, v give 1e-12 or better).
  CHECK(zt.x[1] == qfusion::sim::ZigguratTables::kR);
  CHECK(std::abs(zt.x[0] * zt.f[1] - v) < 1e-15);
  for (int i = 1; i < L - 1; ++i) CHECK(std::abs(zt.x[i] * (zt.f[i + 1] - zt.f[i]) - v) < 1e-15);
  CHECK(std::abs(zt.x[L - 1] * (1.0 - zt.f[L - 1]) - v) < 1e-11);
  CHECK(zt.x[L] == 0.0);
  for (int i = 0; i < L; ++i) CHECK(zt.x[i] > zt.x[i + 1]);

  // Chi-square of 200 equiprobable bins of Phi(z) over n = 2e6 deviates:
  // 199 dof, mean 199, sd sqrt(2 * 199) = 20; bound at mean + 5 sd = 300.
  Xoshiro256pp g(77);
  constexpr int n = 2'000'000, bins = 200;
  std::vector<double> count(bins, 0.0);
  int beyond_r = 0, beyond_45 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = g.gaussian();
    int b = static_cast<int>(qfusion::testsupport::normal_cdf(z) * bins);
    if (b >= bins) b = bins - 1;
    count[static_cast<std::size_t>(b)] += 1.0;
    beyond_r += std::abs(z) > qfusion::sim::ZigguratTables::kR ? 1 : 0;
    beyond_45 += std::abs(z) > 4.5 ? 1 : 0;
  }
  double chi2 = 0.0;
  const double e = static_cast<double>(n) / bins;
  for (double c : count) chi2 += (c - e) * (c - e) / e;
  CHECK(chi2 < 300.0);
  // The tail method: P(|z| > r) = 2.58e-4 (n p = 516, sd 23) and
  // P(|z| > 4.5) = 6.80e-6 (n p = 13.6, sd 3.7); 5 sd each.
  const double p_r = 2.0 * (1.0 - qfusion::testsupport::normal_cdf(qfusion::sim::ZigguratTables::kR));
  CHECK(std::abs(beyond_r - n * p_r) < 5.0 * std::sqrt(n * p_r));
  const double p45 = 2.0 * (1.0 - qfusion::testsupport::normal_cdf(4.5));
  CHECK(std::abs(beyond_45 - n * p45) < 5.0 * std::sqrt(n * p45) + 1.0);
}

TEST_CASE("batch draws give exactly the sequence of single draws", "[sim][rng]") {
  for (std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{1000}}) {
    Xoshiro256pp a(31), b(31);
    std::vector<double> z(n), u(n);
    a.gaussians(z.data(), n);
    for (std::size_t i = 0; i < n; ++i) REQUIRE(z[i] == b.gaussian());
    a.signed_uniforms(u.data(), n);
    for (std::size_t i = 0; i < n; ++i) REQUIRE(u[i] == b.signed_uniform());
    REQUIRE(a.next() == b.next());
  }
  // signed_uniform is on [-1, 1) with variance 1/3 (SE sqrt(4/45/n)).
  Xoshiro256pp g(5);
  constexpr int n = 400'000;
  double s2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = g.signed_uniform();
    REQUIRE(x >= -1.0);
    REQUIRE(x < 1.0);
    s2 += x * x;
  }
  CHECK(std::abs(s2 / n - 1.0 / 3.0) < 5.0 * std::sqrt(4.0 / 45.0 / n));
}

TEST_CASE("derive_seed: distinct seeds per (campaign, run, stream)", "[sim][rng]") {
  std::set<std::uint64_t> seen;
  int count = 0;
  for (std::uint64_t campaign : {0ull, 1ull, 2ull, 0xFFFFFFFFFFFFFFFFull}) {
    for (std::uint64_t run = 0; run < 500; ++run) {
      for (std::uint64_t stream = 1; stream <= 4; ++stream) {
        seen.insert(derive_seed(campaign, run, stream));
        ++count;
      }
    }
  }
  CHECK(seen.size() == static_cast<std::size_t>(count));
  // Pure function of its inputs (what makes Monte Carlo thread-count independent).
  CHECK(derive_seed(5, 17, Stream::AtomNoise) == derive_seed(5, 17, Stream::AtomNoise));
  static_assert(derive_seed(1, 2, 3) == derive_seed(1, 2, 3));
}

TEST_CASE("streams of one run, and neighbouring runs, are uncorrelated", "[sim][rng]") {
  // Sample correlation of n pairs of independent variables has SE 1/sqrt(n).
  constexpr int n = 200'000;
  const double tol = 5.0 / std::sqrt(static_cast<double>(n));
  auto corr = [](Xoshiro256pp a, Xoshiro256pp b) {
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    for (int i = 0; i < n; ++i) {
      const double x = a.gaussian(), y = b.gaussian();
      sa += x;
      sb += y;
      saa += x * x;
      sbb += y * y;
      sab += x * y;
    }
    const double ma = sa / n, mb = sb / n;
    return (sab / n - ma * mb) / std::sqrt((saa / n - ma * ma) * (sbb / n - mb * mb));
  };
  const Stream streams[] = {Stream::Truth, Stream::ClassicalNoise, Stream::ClassicalBias, Stream::AtomNoise};
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      CHECK(std::abs(corr(make_stream(9, 3, streams[i]), make_stream(9, 3, streams[j]))) < tol);
    }
  }
  CHECK(std::abs(corr(make_stream(9, 3, Stream::Truth), make_stream(9, 4, Stream::Truth))) < tol);
  CHECK(std::abs(corr(make_stream(9, 3, Stream::Truth), make_stream(10, 3, Stream::Truth))) < tol);
  // Lag-1 correlation within a stream.
  Xoshiro256pp g = make_stream(9, 3, Stream::Truth);
  Xoshiro256pp h = g;
  h.gaussian();
  CHECK(std::abs(corr(g, h)) < tol);
}
