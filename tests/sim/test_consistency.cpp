// Engine-level consistency: the full engine (core::Engine fed by the
// simulator's truth, classical sensor and atom sensor through sim::Scenario)
// over N independent runs, with what it reports about its bias and what the
// Monte Carlo propagator predicts for velocity and position, against the
// simulated truth.
//
// Case: figs6-8 in qfusion mode (band-limited Gauss-Markov truth, 200 Hz
// classical, 1 Hz shots, acceleration noise, 1000 s) with one change: every
// run draws its constant bias from the filter's own prior,
// b_c ~ N(0, sigma_b0^2), sigma_b0 = 1e-2 m/s^2. (The default scenario fixes
// b_c = 1e-3, well inside that prior, so the filter is conservative until the
// data dominate the prior; with the truth drawn from the model's priors the
// model claims consistency at every time, the first shots included.) The
// Gauss-Markov bias starts from its stationary law, as the filter assumes.
//
// What the engine reports per classical sample: FusedOutput::bias (b_hat) and
// accel_sigma = sqrt((P_bb(t) + sigma_c^2) / (1 + s)^2). The scale factor is
// not estimated here (s = 0), so P_bb(t) = accel_sigma^2 - sigma_c^2 is the
// bias variance the engine claims at that sample, its growth since the last
// update included. (b_hat itself is the estimate at the last update, not
// decayed to the sample: at most (1 - e^{-1 s / 2000 s}) |b_gm| ~ 1e-6
// m/s^2 against a sigma of 2e-4.) The runner records both at the first
// sample at or after each bin end (RunBins::kBiasError = b_hat - b,
// kAccelSigma).
//
// 1. Ensemble NEES of the bias at checkpoint t over the N runs:
//      NEES(t) = (1/N) sum_r e_r^2 / P_r,   e_r = b_hat_r(t) - b_r(t).
//    If the engine is consistent, e_r / sqrt(P_r) ~ N(0, 1), independent
//    across runs (each run has its own random streams), so N NEES ~ chi^2(N)
//    (one state: the total bias, the only one the engine reports). Two-sided
//    99.9 % interval chi^2_{0.0005}(N) <= N NEES <= chi^2_{0.9995}(N), the
//    quantiles by Wilson-Hilferty,
//      chi^2_p(k) ~ k (1 - 2/(9k) + z_p sqrt(2/(9k)))^3,   z_0.9995 = 3.2905,
//    which at k = 200 gives 140.62 and 272.47 against the exact 140.66 and
//    272.42 (0.03 % wider on both sides): NEES in [0.703, 1.362]. A bias
//    sigma 10x too optimistic multiplies NEES by 100, 10x too pessimistic by
//    1/100. The mean normalised error zbar = (1/N) sum e_r / sqrt(P_r) is
//    N(0, 1/N): |zbar| <= 3.2905 / sqrt(N) = 0.233 (a biased estimate).
//    (N = 50, the cross presets: NEES in [0.468, 1.793], |zbar| <= 0.465.)
// 2. The propagator's velocity and position sigma (montecarlo.hpp) against
//    the Monte Carlo RMS: rho(t) = rms_pred / rms_err
//    = sqrt(sum_r s_r^2 / sum_r e_r^2). Consistent means e_r = s_r z_r with
//    z_r iid N(0, 1); with equal s_r, sum e^2 / sum s^2 = chi^2(N) / N, so
//    rho = sqrt(N / chi^2(N)) (an inverse chi law) and the 99.9 % interval
//    is [sqrt(N / chi^2_{0.9995}), sqrt(N / chi^2_{0.0005})] = [0.857, 1.193]
//    for N = 200, [0.747, 1.462] for N = 50 (it was [0.6, 1.6] over 32
//    runs, about the exact 32-run 99.9 % interval [0.70, 1.63]). Unequal s_r give
//    sum s_r^2 z_r^2 / sum s_r^2 the variance 2 / N_eff, N_eff = (sum s^2)^2 /
//    sum s^4 <= N. The per-run sigmas differ mainly by when the first shot
//    is accepted: a run that refuses its first shots keeps sigma_b0 t_1
//    (1e-2 m/s per second of waiting) in the propagator's e_v. A quarter of
//    the runs refuse their first shot (ambiguous or low slope under the
//    1e-2 prior), fewer the second and third; at 500 s, against a common
//    (0.038 m/s)^2 (0.054 m/s at 1000 s), s_r^2 = c (1 + u_r) with u = 0.07,
//    0.27, 0.6 for a wait of 1, 2, 3 s, var(u) < 0.01 and N_eff > 0.99 N,
//    which widens the bounds by under 0.5 %. Early on the spread is large,
//    so rho is checked at 500 and 1000 s only (the NEES, normalised per run,
//    covers the early times). No pooling over times: the integrated errors at 500 and 1000 s
//    are strongly correlated and add no degrees of freedom.
//
// Each check holds with probability 0.999 for a random seed; with 14 checks
// the family fails by chance with probability below 1.4 % (union bound). The
// seed is fixed, so the test is reproducible.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/montecarlo.hpp"

using namespace qfusion;

namespace {

// The cross presets run their tests under qemu-user, where 200 runs take
// minutes; they run 50 (tests/sim/CMakeLists.txt), with the bounds for 50.
#ifndef QFUSION_CONSISTENCY_RUNS
#define QFUSION_CONSISTENCY_RUNS 200
#endif
constexpr std::uint64_t kRuns = QFUSION_CONSISTENCY_RUNS;
constexpr std::uint64_t kSeed = 101;
constexpr double kZ = 3.2905267314919;  // z_{0.9995}: two-sided 99.9 %
constexpr double kBinS = 5.0;
const double kNeesTimes[] = {5.0, 50.0, 200.0, 500.0, 1000.0};
const double kRatioTimes[] = {500.0, 1000.0};

// Wilson-Hilferty: the p-quantile of chi^2(k) for the normal quantile z_p.
double chi2_quantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  const double u = 1.0 - c + z * std::sqrt(c);
  return k * u * u * u;
}

// The bounds from the exact chi^2 quantiles (regularised incomplete gamma,
// computed offline), for the run counts the presets use.
struct ExactBounds {
  std::uint64_t runs;
  double nees_lo, nees_hi;  // chi^2_{0.0005}(N) / N, chi^2_{0.9995}(N) / N
  double rho_lo, rho_hi;    // sqrt(N / chi^2_{0.9995}(N)), sqrt(N / chi^2_{0.0005}(N))
};
constexpr ExactBounds kExact[] = {
    {200, 0.703302, 1.362113, 0.856828, 1.192419},
    {50, 0.469219, 1.791210, 0.747183, 1.459863},
};

sim::CaseConfig consistency_case() {
  sim::StudyConfig st = sim::make_study("figs6-8", kSeed, kRuns, 1000.0);
  sim::CaseConfig c = st.cases[1];
  REQUIRE(c.engine.mode == core::Mode::QFusion);
  const double sigma_b0 = core::FilterConfig{}.const_bias_sigma0;
  c.scenario.classical.draw_const_bias = true;
  c.scenario.classical.const_bias_sigma = sigma_b0;
  core::EngineConfig base{};
  base.filter.estimate_scale_factor = false;  // P_bb from accel_sigma needs s = 0
  // The simulated fringe is exactly the configured one: a tracker starting at
  // sigma 0.05 would make the early R (rightly) wider than the truth needs.
  base.fringe.estimate = false;
  c.engine = sim::engine_config(c.scenario, base);
  // engine_config widens the prior to 3 sigma of a drawn bias; here the
  // truth is drawn from the prior itself.
  c.engine.filter.const_bias_sigma0 = sigma_b0;
  return c;
}

struct BiasCheckpoint {
  std::size_t bin = 0;
  double sum_nees = 0.0;  // sum_r e^2 / P
  double sum_z = 0.0;     // sum_r e / sqrt(P)
  std::uint64_t runs = 0;
  std::uint64_t bad_variance = 0;  // P <= 0 or not finite
};

}  // namespace

TEST_CASE("ensemble NEES of the engine bias and the propagator sigma ratio are chi-square consistent",
          "[sim][consistency]") {
  const sim::CaseConfig c = consistency_case();
  REQUIRE(!c.engine.filter.estimate_scale_factor);  // P_bb = accel_sigma^2 - sigma_c^2 needs s = 0
  const double var_c = c.engine.classical.white_sigma * c.engine.classical.white_sigma;

  std::vector<BiasCheckpoint> cps;
  for (double t : kNeesTimes) {
    BiasCheckpoint cp;
    cp.bin = static_cast<std::size_t>(std::llround(t / kBinS)) - 1;  // bin b ends at (b + 1) * kBinS
    cps.push_back(cp);
  }
  sim::CampaignOptions opt;
  opt.runs = kRuns;
  opt.threads = 2;
  opt.bin_s = kBinS;
  opt.predict = true;
  // Called in run order from the reducing worker, one run at a time.
  opt.on_run = [&](std::uint64_t, const sim::RunBins& b, std::span<const double>) {
    for (BiasCheckpoint& cp : cps) {
      if (cp.bin >= b.bins || b.reached[cp.bin] == 0) continue;
      const double* at = &b.at[cp.bin * sim::RunBins::kAtFields];
      const double e = at[sim::RunBins::kBiasError];
      const double p = at[sim::RunBins::kAccelSigma] * at[sim::RunBins::kAccelSigma] - var_c;
      ++cp.runs;
      if (!(p > 0.0) || !std::isfinite(p) || !std::isfinite(e)) {
        ++cp.bad_variance;
        continue;
      }
      cp.sum_nees += e * e / p;
      cp.sum_z += e / std::sqrt(p);
    }
  };
  const sim::CampaignResult r = sim::run_campaign(c, opt);
  REQUIRE(r.engine_refused == 0);
  REQUIRE(r.fused_unmatched == 0);
  CHECK(r.fringes.undetected_wrong == 0);

  const double n = static_cast<double>(kRuns);
  const double nees_lo = chi2_quantile(n, -kZ) / n, nees_hi = chi2_quantile(n, kZ) / n;
  // Wilson-Hilferty against the exact quantiles: within 0.4 % here, and
  // always a little wider.
  const ExactBounds* exact = nullptr;
  for (const ExactBounds& eb : kExact) {
    if (eb.runs == kRuns) exact = &eb;
  }
  REQUIRE(exact != nullptr);
  CHECK(nees_lo <= exact->nees_lo);
  CHECK(nees_lo == Approx(exact->nees_lo).epsilon(4e-3));
  CHECK(nees_hi >= exact->nees_hi);
  CHECK(nees_hi == Approx(exact->nees_hi).epsilon(4e-3));
  const double z_max = kZ / std::sqrt(n);
  for (std::size_t i = 0; i < cps.size(); ++i) {
    const BiasCheckpoint& cp = cps[i];
    REQUIRE(cp.runs == kRuns);
    CHECK(cp.bad_variance == 0);
    const double nees = cp.sum_nees / n, zbar = cp.sum_z / n;
    INFO("t = " << kNeesTimes[i] << " s: bias NEES " << nees << " in [" << nees_lo << ", " << nees_hi
                << "], mean e/sigma " << zbar << " within +-" << z_max);
    CHECK(nees > nees_lo);
    CHECK(nees < nees_hi);
    CHECK(std::abs(zbar) < z_max);
  }

  const double rho_lo = std::sqrt(n / chi2_quantile(n, kZ)), rho_hi = std::sqrt(n / chi2_quantile(n, -kZ));
  CHECK(rho_lo <= exact->rho_lo);
  CHECK(rho_lo == Approx(exact->rho_lo).epsilon(4e-3));
  CHECK(rho_hi >= exact->rho_hi);
  CHECK(rho_hi == Approx(exact->rho_hi).epsilon(4e-3));
  for (double t : kRatioTimes) {
    const std::size_t b = r.bin_at(t);
    REQUIRE(b < r.bins);
    REQUIRE(r.reached[b] == kRuns);
    const double rho_v = r.rms_pred(b, sim::kPredVelocity) / r.rms_at(b, sim::RunBins::kFusedV);
    const double rho_p = r.rms_pred(b, sim::kPredPosition) / r.rms_at(b, sim::RunBins::kFusedP);
    INFO("t = " << t << " s: predicted / Monte Carlo RMS, velocity " << rho_v << " (predicted "
                << r.rms_pred(b, sim::kPredVelocity) << " m/s), position " << rho_p << " (predicted "
                << r.rms_pred(b, sim::kPredPosition) << " m), bounds [" << rho_lo << ", " << rho_hi << "]");
    CHECK(rho_v > rho_lo);
    CHECK(rho_v < rho_hi);
    CHECK(rho_p > rho_lo);
    CHECK(rho_p < rho_hi);
  }
}
