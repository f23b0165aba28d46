// The overlapping Allan deviation estimator (sim/allan.hpp) against the
// direct formula, against the analytic curves of white noise and of a
// first-order Gauss-Markov process, and the IEEE 1293 read-offs.
//
// Tolerances. For a power-law noise the overlapping estimator satisfies, to
// a good approximation, AVAR_hat edf / AVAR ~ chi-square(edf), with the
// equivalent degrees of freedom of Howe, Allan & Barnes (1981) as tabulated
// in NIST SP 1065 Table 5 (sim::allan_edf, formulas in allan.hpp). Each
// octave is checked against the two-sided chi-square interval at z = 4
// (probability 6.3e-5 outside per octave; with <= 14 octaves per curve a
// false failure has probability < 1e-3 for a random seed, and the seeds are
// fixed, so the test is deterministic). The Gauss-Markov process is not a
// power law: between the white-FM regime (tau >> T_c) and the random-walk-FM
// one (tau << T_c) its edf lies between theirs, and the smaller of the two
// (the wider interval) is used. The edf formulas themselves are checked
// against the empirical edf 2 E[A]^2 / Var[A] of A = AVAR_hat over
// independent realisations.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/allan.hpp"
#include "qfusion/sim/allan_study.hpp"
#include "qfusion/sim/rng.hpp"

using namespace qfusion;

namespace {

constexpr double kZ = 4.0;

std::vector<double> white(std::uint64_t seed, std::size_t n, double sigma) {
  sim::Xoshiro256pp rng(seed);
  std::vector<double> y(n);
  for (auto& v : y) v = sigma * rng.gaussian();
  return y;
}

// Exact first-order Gauss-Markov samples, stationary start (as the classical
// sensor's bias): b_{k+1} = rho b_k + sigma sqrt(1 - rho^2) z.
std::vector<double> gauss_markov(std::uint64_t seed, std::size_t n, double sigma, double tau0, double tc) {
  sim::Xoshiro256pp rng(seed);
  const double rho = std::exp(-tau0 / tc);
  const double step = sigma * std::sqrt(1.0 - rho * rho);
  std::vector<double> y(n);
  double b = sigma * rng.gaussian();
  for (auto& v : y) {
    v = b;
    b = rho * b + step * rng.gaussian();
  }
  return y;
}

sim::AllanAccumulator accumulate(const std::vector<double>& y, double tau0) {
  sim::AllanAccumulator acc(tau0, y.size());
  for (double v : y) acc.push(v);
  return acc;
}

// AVAR_hat edf / AVAR inside the two-sided chi-square(edf) interval at z.
bool in_chi2_interval(double avar_hat, double avar_true, double edf, double z) {
  const double x = avar_hat * edf / avar_true;
  return x >= sim::chi2_quantile(edf, -z) && x <= sim::chi2_quantile(edf, z);
}

}  // namespace

TEST_CASE("allan: cumulative-sum estimator equals the direct formula", "[sim][allan]") {
  const std::vector<double> y = white(11, 1001, 0.3);
  const sim::AllanAccumulator acc = accumulate(y, 0.01);
  REQUIRE(acc.size() == y.size());
  for (std::uint64_t m : {1u, 2u, 3u, 7u, 64u, 250u, 500u}) {
    const double direct = sim::allan_variance_direct(y, m);
    INFO("m " << m);
    CHECK(acc.avar(m) == Approx(direct).epsilon(1e-12));
  }
  CHECK(acc.avar(501) == 0.0);  // needs N >= 2m + 1
  CHECK(acc.avar(0) == 0.0);
  // octaves(): m = 1, 2, 4, ... with at least min_terms terms.
  const std::vector<std::uint64_t> oct = acc.octaves(2);
  REQUIRE(!oct.empty());
  CHECK(oct.front() == 1u);
  CHECK(oct.back() == 256u);  // 1001 - 512 + 1 >= 2, 1001 - 1024 + 1 < 2
  CHECK(acc.mean() == Approx(std::accumulate(y.begin(), y.end(), 0.0) / 1001.0).margin(1e-15));
}

TEST_CASE("allan: a constant offset changes nothing (compensated cumulative sums)", "[sim][allan]") {
  // 2^20 samples on an offset of 1e3: plain cumulative sums would reach 1e9
  // and lose ~1e-7 absolute per sum against second differences of ~1e-2.
  const std::vector<double> y = white(12, std::size_t{1} << 20, 0.01);
  std::vector<double> shifted(y.size());
  std::transform(y.begin(), y.end(), shifted.begin(), [](double v) { return v + 1e3; });
  const sim::AllanAccumulator a = accumulate(y, 1.0);
  const sim::AllanAccumulator b = accumulate(shifted, 1.0);
  for (std::uint64_t m = 1; m <= (std::uint64_t{1} << 17); m *= 8) {
    INFO("m " << m);
    // The shifted inputs themselves carry rounding of 1e3 * 2^-53 = 1e-13
    // each, a relative 1e-11 of the 1e-2 noise.
    CHECK(b.avar(m) == Approx(a.avar(m)).epsilon(1e-8));
  }
}

TEST_CASE("allan: white noise matches sigma_A(tau) = sigma / sqrt(tau f_s)", "[sim][allan]") {
  const double sigma = 1.4e-3;
  const double fs = 200.0;
  for (std::uint64_t seed : {21u, 22u}) {
    const std::vector<double> y = white(seed, std::size_t{1} << 16, sigma);
    const sim::AllanAccumulator acc = accumulate(y, 1.0 / fs);
    const std::vector<std::uint64_t> ms = acc.octaves(2);
    const auto pts = acc.evaluate(ms, sim::AllanNoise::WhiteFM, false);
    int checked = 0;
    for (const sim::AllanPoint& p : pts) {
      if (p.m > y.size() / 8) continue;  // at least 8 block lengths
      const double expect = sim::allan_variance_white(sigma, p.m);
      CHECK(std::sqrt(expect) == Approx(sigma / std::sqrt(p.tau * fs)).epsilon(1e-12));
      INFO("seed " << seed << " tau " << p.tau << " adev " << p.adev << " expected " << std::sqrt(expect)
                   << " edf " << p.edf);
      CHECK(in_chi2_interval(p.avar, expect, p.edf, kZ));
      // The reported 1-sigma interval brackets the estimate.
      CHECK(p.adev_lo < p.adev);
      CHECK(p.adev_hi > p.adev);
      ++checked;
    }
    CHECK(checked == 14);
  }
}

TEST_CASE("allan: Gauss-Markov closed form, discrete and continuous", "[sim][allan]") {
  // m = 1: AVAR = E[(y1 - y0)^2] / 2 = sigma^2 (1 - rho).
  const double rho = std::exp(-0.01);
  CHECK(sim::allan_variance_gauss_markov(2.0, 1.0, 100.0, 1) == Approx(4.0 * (1.0 - rho)).epsilon(1e-12));
  // Brute force of (Var S - Cov(S1, S2)) / m^2 from the correlation rho^|k|.
  for (std::uint64_t m : {2u, 5u, 37u}) {
    double var_s = 0.0, cov = 0.0;
    for (std::uint64_t i = 0; i < m; ++i) {
      for (std::uint64_t j = 0; j < m; ++j) var_s += std::pow(rho, std::fabs(static_cast<double>(i) - static_cast<double>(j)));
      for (std::uint64_t j = m; j < 2 * m; ++j) cov += std::pow(rho, static_cast<double>(j - i));
    }
    const double md = static_cast<double>(m);
    CHECK(sim::allan_variance_gauss_markov(1.0, 1.0, 100.0, m) == Approx((var_s - cov) / (md * md)).epsilon(1e-10));
  }
  // The continuous limit: relative difference ~ 1/(2 m^2) + O((tau0/T_c)^2).
  const double x = 1e-3;  // tau0 / T_c
  for (std::uint64_t m : {4u, 10u, 100u, 1000u, 10000u, 100000u}) {
    const double d = sim::allan_variance_gauss_markov(1.0, x, 1.0, m);
    const double c = sim::allan_variance_gauss_markov_continuous(1.0, 1.0, x * static_cast<double>(m));
    INFO("m " << m);
    CHECK(std::fabs(d / c - 1.0) <= 1.0 / static_cast<double>(m * m) + x * x);
  }
  // The continuous curve's known landmarks: peak 0.6174 sigma at 1.8926 T_c;
  // 2 sigma^2 tau / (3 T_c) for tau << T_c; 2 sigma^2 T_c / tau for tau >> T_c.
  CHECK(std::sqrt(sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1.8926)) == Approx(0.61736).epsilon(1e-4));
  CHECK(sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1.8526) <
        sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1.8926));
  CHECK(sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1.9326) <
        sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1.8926));
  CHECK(sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1e-3) == Approx(2e-3 / 3.0).epsilon(1e-3));
  CHECK(sim::allan_variance_gauss_markov_continuous(1.0, 1.0, 1e4) == Approx(2e-4).epsilon(2e-4));
}

TEST_CASE("allan: a Gauss-Markov process matches its closed form within the edf bounds", "[sim][allan]") {
  const double sigma = 1e-3;
  const double tau0 = 1.0;
  const double tc = 64.0;
  const std::size_t n = std::size_t{1} << 17;
  for (std::uint64_t seed : {31u, 32u}) {
    const std::vector<double> y = gauss_markov(seed, n, sigma, tau0, tc);
    const sim::AllanAccumulator acc = accumulate(y, tau0);
    const auto pts = acc.evaluate(acc.octaves(2), sim::AllanNoise::WhiteFM, false);
    int checked = 0;
    for (const sim::AllanPoint& p : pts) {
      if (p.m > n / 8) continue;
      const double expect = sim::allan_variance_gauss_markov(sigma, tau0, tc, p.m);
      const double edf = std::min(sim::allan_edf(sim::AllanNoise::WhiteFM, n, p.m),
                                  sim::allan_edf(sim::AllanNoise::RandomWalkFM, n, p.m));
      INFO("seed " << seed << " tau " << p.tau << " adev " << p.adev << " expected " << std::sqrt(expect) << " edf "
                   << edf);
      CHECK(in_chi2_interval(p.avar, expect, edf, kZ));
      ++checked;
    }
    CHECK(checked == 15);
  }
}

TEST_CASE("allan: the edf approximations match the scatter over realisations", "[sim][allan]") {
  // A_r = AVAR_hat of realisation r; if A edf / AVAR ~ chi2(edf) then
  // edf = 2 E[A]^2 / Var A. With R = 300 realisations the empirical edf has
  // a relative standard deviation of about sqrt(2 / R) = 8 % (the sample
  // variance of a near-normal A), so +-35 % is over 4 sigma.
  const int reps = 300;
  const std::size_t n = 2048;
  struct Case {
    sim::AllanNoise noise;
    std::uint64_t m;
  };
  for (const Case c : {Case{sim::AllanNoise::WhiteFM, 4}, Case{sim::AllanNoise::WhiteFM, 64},
                       Case{sim::AllanNoise::RandomWalkFM, 4}, Case{sim::AllanNoise::RandomWalkFM, 32}}) {
    sim::Xoshiro256pp rng(41 + c.m + static_cast<std::uint64_t>(c.noise));
    double s = 0.0, ss = 0.0;
    for (int r = 0; r < reps; ++r) {
      sim::AllanAccumulator acc(1.0, n);
      double walk = 0.0;
      for (std::size_t k = 0; k < n; ++k) {
        const double z = rng.gaussian();
        if (c.noise == sim::AllanNoise::RandomWalkFM) {
          walk += z;
          acc.push(walk);
        } else {
          acc.push(z);
        }
      }
      const double a = acc.avar(c.m);
      s += a;
      ss += a * a;
    }
    const double mean = s / reps;
    const double var = (ss - reps * mean * mean) / (reps - 1);
    const double edf_emp = 2.0 * mean * mean / var;
    const double edf = sim::allan_edf(c.noise, n, c.m);
    INFO(sim::to_string(c.noise) << " m " << c.m << ": empirical edf " << edf_emp << ", formula " << edf);
    CHECK(edf_emp == Approx(edf).epsilon(0.35));
  }
}

TEST_CASE("allan: IEEE 1293 read-offs from an analytic white + Gauss-Markov curve", "[sim][allan]") {
  // The classical sensor of the paper: white 1.4e-3 per 200 Hz sample
  // (N = 9.9e-5 m/s/sqrt(s)), GM bias sigma 1e-3, T_c = 2000 s
  // (K = sigma sqrt(2 / T_c) = 3.16e-5 m/s^2/sqrt(s) for tau << T_c).
  const double sw = 1.4e-3, fs = 200.0, sg = 1e-3, tc = 2000.0;
  std::vector<sim::AllanPoint> curve;
  for (std::uint64_t m = 1; m <= (std::uint64_t{1} << 20); m *= 2) {
    sim::AllanPoint p{};
    p.m = m;
    p.tau = static_cast<double>(m) / fs;
    p.avar = sim::allan_variance_white(sw, m) + sim::allan_variance_gauss_markov(sg, 1.0 / fs, tc, m);
    p.adev = std::sqrt(p.avar);
    curve.push_back(p);
  }
  const sim::AllanReadout r = sim::allan_readout(curve);
  REQUIRE(r.white_found);
  // The -1/2 line is fitted where the GM part is still < 1 % of the variance.
  CHECK(r.vrw == Approx(sw / std::sqrt(fs)).epsilon(0.01));
  CHECK(r.white_tau_lo == Approx(1.0 / fs));
  REQUIRE(r.floor_found);
  // The minimum, where white and rate-random-walk variances are equal:
  // N^2 / tau = K^2 tau / 3 -> tau = sqrt(3) N / K = 5.4 s.
  CHECK(r.tau_min > 2.0);
  CHECK(r.tau_min < 11.0);
  CHECK(r.bias_instability == Approx(r.adev_min / 0.6642824702679600));
  REQUIRE(r.rrw_found);
  CHECK(r.rrw == Approx(sg * std::sqrt(2.0 / tc)).epsilon(0.15));
  CHECK(r.rrw_tau_hi < tc);
}

TEST_CASE("allan: the 6 h static run keeps its fringes right and the fused output within 1.05x classical to 40 s",
          "[sim][allan]") {
  // The static study of docs/RESULTS.md in qfusion mode with the defaults
  // (fringe estimate on, window smoother, output blend). At rest every shot
  // has one phase: without the phase-spread gate (phase_diversity.hpp) the
  // fringe estimate walks with the bias into wrong fringes (440 in this
  // run) and the fused Allan deviation grows as a random walk. Ratio bound:
  // the 1.05; the classical and fused curves share the classical
  // noise, so their ratio scatters far less than either curve's own edf
  // interval (measured 1.033 at most).
  sim::ScenarioConfig sc{};
  sc.seed = 1;
  sc.duration_s = 6.0 * 3600.0;
  const sim::AllanStudyResult r = sim::run_allan_study(sc, core::EngineConfig{}, {});
  REQUIRE(r.run.engine_configured);
  CHECK(r.run.fringe.wrong == 0);
  CHECK(r.run.fringe.accepted > 20000);
  REQUIRE(r.fused.points.size() == r.classical.points.size());
  int compared = 0;
  for (std::size_t i = 0; i < r.fused.points.size(); ++i) {
    const double tau = r.fused.points[i].tau;
    if (tau > 41.0) break;
    INFO("tau " << tau << " fused " << r.fused.points[i].adev << " classical " << r.classical.points[i].adev);
    CHECK(r.fused.points[i].adev <= 1.05 * r.classical.points[i].adev);
    ++compared;
  }
  CHECK(compared >= 13);
}
