// Exact binomial sampler: log-factorials, moments, and exactness of both
// methods (inversion, BTRS) by a chi-square test against the pmf.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "qfusion/sim/binomial.hpp"

using qfusion::sim::binomial;
using qfusion::sim::binomial_btrs;
using qfusion::sim::binomial_inversion;
using qfusion::sim::log_factorial;
using qfusion::sim::Xoshiro256pp;

namespace {

// Upper chi-square quantile by Wilson-Hilferty, z = 4.75 (tail ~1e-6).
double chi2_upper(double dof, double z = 4.75) {
  const double a = 2.0 / (9.0 * dof);
  const double c = 1.0 - a + z * std::sqrt(a);
  return dof * c * c * c;
}

double pmf(std::uint64_t n, std::uint64_t k, double p) {
  const long double ln = std::lgamma(static_cast<long double>(n) + 1) - std::lgamma(static_cast<long double>(k) + 1) -
                         std::lgamma(static_cast<long double>(n - k) + 1) +
                         static_cast<long double>(k) * std::log(static_cast<long double>(p)) +
                         static_cast<long double>(n - k) * std::log1p(-static_cast<long double>(p));
  return static_cast<double>(std::exp(ln));
}

// Pearson chi-square of `draws` samples against Binomial(n, p), pooling the
// tails so that every bin expects at least 5 counts. Returns {chi2, dof}.
template <class Sampler>
std::pair<double, double> chi_square(Sampler&& sample, std::uint64_t n, double p, int draws) {
  const std::size_t nn = static_cast<std::size_t>(n);  // small N: fits size_t on 32-bit ABIs
  std::vector<double> counts(nn + 1, 0.0);
  for (int i = 0; i < draws; ++i) {
    const std::uint64_t k = sample();
    REQUIRE(k <= n);
    counts[static_cast<std::size_t>(k)] += 1.0;
  }
  std::vector<double> e(nn + 2, 0.0), rest(nn + 2, 0.0);  // expected counts, and their suffix sums
  for (std::size_t k = 0; k <= nn; ++k) e[k] = draws * pmf(n, k, p);
  for (std::size_t k = nn + 1; k-- > 0;) rest[k] = rest[k + 1] + e[k];
  double chi2 = 0.0;
  int bins = 0;
  double obs = 0.0, expct = 0.0;
  for (std::size_t k = 0; k <= nn; ++k) {
    obs += counts[k];
    expct += e[k];
    if (expct >= 5.0 && rest[k + 1] >= 5.0) {  // close the bin; the rest still fills one
      chi2 += (obs - expct) * (obs - expct) / expct;
      ++bins;
      obs = expct = 0.0;
    }
  }
  if (expct > 0.0) {
    chi2 += (obs - expct) * (obs - expct) / expct;
    ++bins;
  }
  return {chi2, static_cast<double>(bins - 1)};
}

}  // namespace

TEST_CASE("log_factorial: table and Stirling series", "[sim][binomial]") {
  for (std::uint64_t k = 0; k <= 2000; ++k) {
    const double ref = std::lgamma(static_cast<double>(k) + 1.0);
    INFO("k = " << k);
    REQUIRE(std::abs(log_factorial(k) - ref) <= 1e-13 * std::max(1.0, ref));
  }
  CHECK(std::abs(log_factorial(1'000'000) - std::lgamma(1'000'001.0)) <= 1e-13 * 1.3e7);
}

TEST_CASE("binomial: edge cases", "[sim][binomial]") {
  Xoshiro256pp g(1);
  CHECK(binomial(g, 0, 0.3) == 0);
  CHECK(binomial(g, 100, 0.0) == 0);
  CHECK(binomial(g, 100, -0.5) == 0);
  CHECK(binomial(g, 100, 1.0) == 100);
  CHECK(binomial(g, 100, 1.5) == 100);
  CHECK(binomial(g, 100, std::numeric_limits<double>::quiet_NaN()) == 0);
  Xoshiro256pp a(5), b(5);
  for (int i = 0; i < 100; ++i) REQUIRE(binomial(a, 10000, 0.37) == binomial(b, 10000, 0.37));
}

TEST_CASE("binomial: mean N p and variance N p (1 - p) at the atom numbers", "[sim][binomial]") {
  // M draws: SE(mean) = sqrt(N p q / M); SE(sample variance) ~ N p q sqrt(2 / M)
  // (the binomial's excess kurtosis (1 - 6pq)/(Npq) is negligible at N = 1e4).
  constexpr int M = 200'000;
  Xoshiro256pp g(99);
  for (double p : {0.5, 0.3, 0.9, 0.02, 0.9995}) {
    const std::uint64_t N = 10000;
    double s1 = 0.0, s2 = 0.0;
    for (int i = 0; i < M; ++i) {
      const auto k = static_cast<double>(binomial(g, N, p));
      s1 += k;
      s2 += k * k;
    }
    const double mean = s1 / M;
    const double var = s2 / M - mean * mean;
    const double npq = static_cast<double>(N) * p * (1.0 - p);
    INFO("p = " << p);
    CHECK(std::abs(mean - static_cast<double>(N) * p) < 5.0 * std::sqrt(npq / M));
    CHECK(std::abs(var - npq) < 5.0 * npq * std::sqrt(2.0 / M) + 1e-9);
  }
}

TEST_CASE("binomial is exact: chi-square against the pmf for small N", "[sim][binomial]") {
  // Under H0 the Pearson statistic is chi-square with (bins - 1) dof; we accept
  // below its 1 - 1e-6 quantile (Wilson-Hilferty), so a real defect of the
  // sampler (e.g. a wrong hat, a missing squeeze bound) fails while sampling
  // noise does not. 200k draws resolve pmf errors of ~1% in the main bins.
  constexpr int M = 200'000;
  struct Case {
    std::uint64_t n;
    double p;
  };
  SECTION("dispatch: inversion below N p = 10, BTRS above, symmetry for p > 1/2") {
    for (Case c : {Case{20, 0.3}, Case{5, 0.5}, Case{50, 0.4}, Case{100, 0.8}, Case{1000, 0.05}, Case{200, 0.04}}) {
      Xoshiro256pp g(1000 + c.n);
      const auto [chi2, dof] = chi_square([&] { return binomial(g, c.n, c.p); }, c.n, c.p, M);
      INFO("n = " << c.n << " p = " << c.p << " chi2 = " << chi2 << " dof = " << dof);
      CHECK(chi2 < chi2_upper(dof));
    }
  }
  SECTION("BTRS alone, down to its N p = 10 limit") {
    for (Case c : {Case{25, 0.4}, Case{30, 0.5}, Case{400, 0.1}, Case{10000, 0.5}}) {
      Xoshiro256pp g(2000 + c.n);
      const auto [chi2, dof] = chi_square([&] { return binomial_btrs(g, c.n, c.p); }, c.n, c.p, M);
      INFO("n = " << c.n << " p = " << c.p << " chi2 = " << chi2 << " dof = " << dof);
      CHECK(chi2 < chi2_upper(dof));
    }
  }
  SECTION("inversion alone, also above its usual range") {
    for (Case c : {Case{12, 0.25}, Case{100, 0.3}}) {
      Xoshiro256pp g(3000 + c.n);
      const auto [chi2, dof] = chi_square([&] { return binomial_inversion(g, c.n, c.p); }, c.n, c.p, M);
      INFO("n = " << c.n << " p = " << c.p << " chi2 = " << chi2 << " dof = " << dof);
      CHECK(chi2 < chi2_upper(dof));
    }
  }
}
