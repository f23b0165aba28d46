// Monte Carlo runner and studies at small N, against closed forms.
//
// Classical-only navigation error. The classical error per sample is
//   e_k = b0 + g_k + w_k,
// b0 the constant bias (fixed at 1e-3 m/s^2 in the default scenario), g_k the
// stationary Gauss-Markov bias (sigma_g, phi = e^{-dt/tau}, so
// Cov(g_j, g_k) = sigma_g^2 phi^|j-k|) and w_k white (sigma_c). The truth is
// integrated with the Hermite rule and the navigation with the trapezoid; on
// the band-limited truth their difference is below 1e-4 m/s after 1000 s
// (docs/simulation.md), against errors of 0.1-1 m/s here, so it is left out.
//
// Velocity after n steps (trapezoid, v = 0 at sample 0):
//   e_v(n) = dt sum_{k=0..n} a_k e_k,  a_0 = a_n = 1/2, a_k = 1 otherwise;
// position (trapezoid of v, p = 0 at sample 0):
//   e_p(n) = sum_{m=1..n} (dt/2)(e_v(m-1) + e_v(m)) = dt^2 sum_k c_k e_k,
//   c_0 = (n - 1/2)/2, c_k = n - k (0 < k < n), c_n = 1/4.
// So for weights u_k (a_k dt or c_k dt^2):
//   E[e^2] = (b0 sum u_k)^2 + sigma_g^2 sum_j sum_k u_j u_k phi^|j-k| + sigma_c^2 sum u_k^2,
// the double sum by the O(n) recursion r_k = phi (r_{k-1} + u_{k-1}):
//   sum_j sum_k u_j u_k phi^|j-k| = sum_k u_k (u_k + 2 r_k).
// Continuous limits (checked too): E[e_v^2] = b0^2 t^2
// + 2 sigma_g^2 tau^2 (t/tau - 1 + e^{-t/tau}) + sigma_c^2 dt t, and the
// mean term of e_p is b0 t^2 / 2.
//
// Tolerance of a Monte Carlo mean square over R independent runs: e is
// Gaussian (mean mu = b0 sum u, variance s^2; the uniform-driven GM steps
// are Gaussian to 3e-6 in kurtosis), so the estimate of E[e^2] = mu^2 + s^2
// has variance (2 s^4 + 4 mu^2 s^2) / R; we allow 5 of its standard errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <string>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/montecarlo.hpp"

using namespace qfusion;

namespace {

struct Moments {
  double mean = 0.0;  // E[e]
  double var = 0.0;   // Var[e]
  double ms() const { return mean * mean + var; }
};

// E and Var of sum_k u_k e_k for the classical error model above.
template <class W>
Moments weighted(std::size_t n, W u, double b0, double sg, double phi, double sc) {
  Moments m;
  double sum_u = 0.0, sum_u2 = 0.0, dbl = 0.0, r = 0.0, u_prev = 0.0;
  for (std::size_t k = 0; k <= n; ++k) {
    const double uk = u(k);
    if (k > 0) r = phi * (r + u_prev);
    dbl += uk * (uk + 2.0 * r);
    sum_u += uk;
    sum_u2 += uk * uk;
    u_prev = uk;
  }
  m.mean = b0 * sum_u;
  m.var = sg * sg * dbl + sc * sc * sum_u2;
  return m;
}

Moments velocity_moments(std::size_t n, double dt, double b0, double sg, double phi, double sc) {
  return weighted(n, [&](std::size_t k) { return (k == 0 || k == n ? 0.5 : 1.0) * dt; }, b0, sg, phi, sc);
}

Moments position_moments(std::size_t n, double dt, double b0, double sg, double phi, double sc) {
  const double nn = static_cast<double>(n);
  return weighted(n,
                  [&](std::size_t k) {
                    const double c = k == 0 ? (nn - 0.5) / 2.0 : (k == n ? 0.25 : nn - static_cast<double>(k));
                    return c * dt * dt;
                  },
                  b0, sg, phi, sc);
}

// 5 standard errors of a mean square of R Gaussian draws.
double ms_tolerance(const Moments& m, double runs) {
  return 5.0 * std::sqrt((2.0 * m.var * m.var + 4.0 * m.mean * m.mean * m.var) / runs);
}

sim::CaseConfig default_case(core::Mode mode, double duration) {
  sim::StudyConfig st = sim::make_study("figs6-8", 11, 1, duration);
  return st.cases[mode == core::Mode::Paper ? 0 : 1];
}

}  // namespace

TEST_CASE("discrete closed forms agree with their continuous limits", "[sim][montecarlo]") {
  const double dt = 0.005, tau = 2000.0, sg = 1e-3, b0 = 1e-3, sc = 1.4e-3;
  const double phi = std::exp(-dt / tau);
  for (double t : {10.0, 100.0, 1000.0}) {
    const auto n = static_cast<std::size_t>(std::llround(t / dt));
    const Moments v = velocity_moments(n, dt, b0, sg, phi, sc);
    const double cont = b0 * b0 * t * t + 2.0 * sg * sg * tau * tau * (t / tau - 1.0 + std::exp(-t / tau)) +
                        sc * sc * dt * t;
    // The discrete and continuous forms differ by O(dt / t) relatively.
    CHECK(v.ms() == Approx(cont).epsilon(2e-3));
    const Moments p = position_moments(n, dt, b0, sg, phi, sc);
    CHECK(p.mean == Approx(b0 * t * t / 2.0).epsilon(1e-9));
  }
}

TEST_CASE("classical-only velocity and position RMS match the trapezoid closed forms", "[sim][montecarlo]") {
  // 64 runs x 200 s (64 * 40001 = 2.6 M samples).
  constexpr std::uint64_t kRuns = 64;
  sim::CaseConfig c = default_case(core::Mode::QFusion, 200.0);
  sim::CampaignOptions opt;
  opt.runs = kRuns;
  opt.threads = 2;
  opt.bin_s = 1.0;
  opt.predict = false;
  const sim::CampaignResult r = sim::run_campaign(c, opt);
  REQUIRE(r.bins == 200);
  REQUIRE(r.fused_unmatched == 0);
  const auto& cl = c.scenario.classical;
  const double dt = 1.0 / cl.rate_hz;
  const double phi = std::exp(-dt / cl.gm_tau_s);
  for (double t : {10.0, 50.0, 100.0, 200.0}) {
    const std::size_t b = r.bin_at(t);
    REQUIRE(b < r.bins);
    REQUIRE(r.reached[b] == kRuns);
    const auto n = static_cast<std::size_t>(std::llround(t / dt));
    const Moments v = velocity_moments(n, dt, cl.const_bias, cl.gm_sigma, phi, cl.white_sigma);
    const Moments p = position_moments(n, dt, cl.const_bias, cl.gm_sigma, phi, cl.white_sigma);
    const double ms_v = std::pow(r.rms_at(b, sim::RunBins::kClassicalV), 2);
    const double ms_p = std::pow(r.rms_at(b, sim::RunBins::kClassicalP), 2);
    INFO("t = " << t << ": ms_v " << ms_v << " vs " << v.ms() << ", ms_p " << ms_p << " vs " << p.ms());
    CHECK(std::abs(ms_v - v.ms()) < ms_tolerance(v, kRuns));
    CHECK(std::abs(ms_p - p.ms()) < ms_tolerance(p, kRuns));
  }
  // Specific force, mean over a bin and the runs: E[e_a^2] = b0^2 + sigma_g^2
  // + sigma_c^2 per sample. Over all 200 bins the estimate pools 64 * 40000
  // samples, but b0 + g is shared within a run: its variance is dominated by
  // the per-run bias, var(mean of g^2 over runs) = 2 sigma_g^4 / R, so the
  // 5-SE bound is 5 sqrt(2 / R) sigma_g^2 (+ the white part's, negligible).
  double s = 0.0, n = 0.0;
  for (std::size_t b = 0; b < r.bins; ++b) {
    s += r.sum_bin_sq[b * sim::RunBins::kSumFields + 0];
    n += static_cast<double>(r.bin_count[b]);
  }
  const double ms_a = s / n;
  const double expect = cl.const_bias * cl.const_bias + cl.gm_sigma * cl.gm_sigma + cl.white_sigma * cl.white_sigma;
  const double tol = 5.0 * std::sqrt((2.0 * std::pow(cl.gm_sigma, 4) + 4.0 * std::pow(cl.const_bias * cl.gm_sigma, 2)) /
                                     static_cast<double>(kRuns));
  CHECK(std::abs(ms_a - expect) < tol);
}

TEST_CASE("fused is at least 10x better than classical at 1000 s (pooled over runs)", "[sim][montecarlo]") {
  // Ratio = sqrt(sum_r e_c(1000)^2 / sum_r e_f(1000)^2) over R = 32 runs.
  // Classical: e_c(1000) ~ N(1.0, 0.92^2) m/s (b0 t plus the GM part, see
  // above), so sum e_c^2 = 0.85 chi'^2(32 dof, lambda 37.6): mean 59, and it
  // falls below 16 (3.6 of its sd below the mean, on the light left tail)
  // with probability ~1e-5. Fused (qfusion): e_f ~ N(0, 0.05^2) (integrated
  // shot noise, docs/simulation.md), sum e_f^2 = 2.5e-3 chi^2(32), above
  // 0.16 with probability ~1e-4 (chi^2_32 > 64). Ratio >= 10 needs
  // sum e_c^2 >= 100 sum e_f^2: it fails with probability < 1e-3 for a
  // random seed; the seed here is fixed, so the test is reproducible.
  constexpr std::uint64_t kRuns = 32;
  sim::CaseConfig c = default_case(core::Mode::QFusion, 1000.0);
  sim::CampaignOptions opt;
  opt.runs = kRuns;
  opt.threads = 2;
  opt.predict = false;
  const sim::CampaignResult r = sim::run_campaign(c, opt);
  const std::size_t b = r.bin_at(1000.0);
  REQUIRE(b == r.bins - 1);
  const double cl = r.rms_at(b, sim::RunBins::kClassicalV);
  const double fu = r.rms_at(b, sim::RunBins::kFusedV);
  INFO("classical " << cl << " m/s, fused " << fu << " m/s");
  CHECK(cl / fu >= 10.0);
  CHECK(r.rms_at(b, sim::RunBins::kClassicalP) / r.rms_at(b, sim::RunBins::kFusedP) >= 10.0);
  CHECK(r.fringes.undetected_wrong == 0);
  // The propagator's sigma against the Monte Carlo RMS is checked over 200
  // runs, with bounds derived for that count, in test_consistency.cpp.
  // accel_sigma is sqrt(var(b_hat) + sigma_c^2) ~ sigma_c once converged.
  CHECK(r.rms_at(b, sim::RunBins::kAccelSigma) == Approx(c.engine.classical.white_sigma).epsilon(0.05));
}

TEST_CASE("the propagator is exact without aiding: sigma matches the closed form", "[sim][montecarlo]") {
  // No shots (shot period beyond the run): the engine never updates, the
  // fused output is the raw classical reading, and the propagator's
  // velocity variance at t is the filter's prior belief
  //   sigma_b0^2 t^2 + 2 sigma_g^2 tau^2 (t/tau - 1 + e^{-t/tau}) + sigma_c^2 dt t,
  // the continuous closed form with b0 ~ N(0, sigma_b0^2): it must match to
  // the discretisation, O(dt/t). One run is enough (no randomness in it).
  sim::CaseConfig c = default_case(core::Mode::QFusion, 100.0);
  c.scenario.atom.shot_period_s = 1e5;
  c.scenario.atom.trigger_offset_s = 5e3;  // the first trigger after the run
  c.engine = sim::engine_config(c.scenario, core::EngineConfig{});
  sim::CampaignOptions opt;
  opt.runs = 1;
  opt.threads = 1;
  const sim::CampaignResult r = sim::run_campaign(c, opt);
  REQUIRE(r.fringes.shots == 0);
  const double sb0 = c.engine.filter.const_bias_sigma0, sg = c.engine.filter.gm_sigma, tau = c.engine.filter.gm_tau_s;
  const double sc = c.engine.classical.white_sigma, dt = 1.0 / c.engine.classical.rate_hz;
  const double phi = std::exp(-dt / tau);
  for (double t : {1.0, 10.0, 100.0}) {
    const std::size_t b = r.bin_at(t);
    const double v2 = sb0 * sb0 * t * t + 2.0 * sg * sg * tau * tau * (t / tau - 1.0 + std::exp(-t / tau)) + sc * sc * dt * t;
    CHECK(std::pow(r.rms_pred(b, sim::kPredVelocity), 2) == Approx(v2).epsilon(1e-7));
    // Position: the discrete form with b0 ~ N(0, sigma_b0^2) (its "mean"
    // term becomes a variance), equal to the continuous one to O(dt / t).
    const auto n = static_cast<std::size_t>(std::llround(t / dt));
    const double p2 = position_moments(n, dt, sb0, sg, phi, sc).ms();
    CHECK(std::pow(r.rms_pred(b, sim::kPredPosition), 2) == Approx(p2).epsilon(2.0 * dt / t));
    CHECK(std::pow(r.rms_pred(b, sim::kPredBias), 2) == Approx(sb0 * sb0 + sg * sg).epsilon(1e-9));
  }
  // The fused output is the classical one.
  const std::size_t last = r.bins - 1;
  CHECK(r.rms_at(last, sim::RunBins::kFusedV) == r.rms_at(last, sim::RunBins::kClassicalV));
}

TEST_CASE("results are identical for 1, 2 and 3 threads (bit-identical JSON)", "[sim][montecarlo]") {
  sim::StudyConfig st = sim::make_study("figs6-8", 5, 7, 30.0);
  st.checkpoints_s = {10.0, 30.0};
  std::string ref;
  for (unsigned threads : {1u, 2u, 3u}) {
    sim::CampaignOptions opt;
    opt.threads = threads;
    const sim::StudyResult r = sim::run_study(st, opt);
    const std::string json = sim::study_json(r, false);
    const std::string csv = sim::study_csv(r);
    if (ref.empty()) {
      ref = json + csv;
      CHECK(json.find("\"undetected_wrong\"") != std::string::npos);
    } else {
      CHECK((json + csv) == ref);
    }
  }
}

TEST_CASE("every study preset builds, names its cases, and runs at tiny N", "[sim][montecarlo]") {
  for (const std::string& name : sim::study_names()) {
    sim::StudyConfig st = sim::make_study(name, 3, 1, 5.0);
    REQUIRE(!st.cases.empty());
    bool paper = false, qfusion = false;
    for (const auto& c : st.cases) {
      paper = paper || c.engine.mode == core::Mode::Paper;
      qfusion = qfusion || c.engine.mode == core::Mode::QFusion;
      CHECK(core::validate(c.engine).ok);
    }
    CHECK(paper);
    CHECK(qfusion);
    st.checkpoints_s = {5.0};
    sim::CampaignOptions opt;
    opt.threads = 1;
    const sim::StudyResult r = sim::run_study(st, opt);
    REQUIRE(r.cases.size() == st.cases.size());
    for (const auto& c : r.cases) {
      CHECK(c.engine_refused == 0);
      CHECK(c.fused_unmatched == 0);
      CHECK(c.reached.back() == 1);
    }
  }
  CHECK_THROWS_AS(sim::make_study("no-such-study"), std::invalid_argument);
}

namespace {

// Wants every sample: the runner then scores each output inside the
// engine's call instead of after the run of samples.
struct SampleCounter final : sim::RunObserver {
  std::uint64_t samples = 0;
  void on_sample(const sim::SampleRecord&) override { ++samples; }
};

}  // namespace

TEST_CASE("a run scores the same in runs of samples as sample by sample (bit for bit)", "[sim][montecarlo]") {
  // Without per-sample callbacks the runner scores a run of classical
  // samples after the engine has seen all of them; with them, each output as
  // it comes. Both must give the same sums, values and bins to the bit
  // (one checkpoint falls between two samples, one bin is not reached).
  for (core::Mode mode : {core::Mode::Paper, core::Mode::QFusion}) {
    INFO("mode " << static_cast<int>(mode));
    sim::ScenarioConfig sc{};
    sc.seed = 3;
    sc.duration_s = 120.0;
    core::EngineConfig base{};
    base.mode = mode;
    const core::EngineConfig ec = sim::engine_config(sc, base);
    sim::RunBins runs_bins, one_bins;
    runs_bins.reset(1'000'000'000, 121);
    one_bins.reset(1'000'000'000, 121);
    sim::RunOptions by_runs;
    by_runs.checkpoints_s = {10.0, 60.0025, 120.0};
    by_runs.bins = &runs_bins;
    SampleCounter counter;
    sim::RunOptions one_by_one = by_runs;
    one_by_one.bins = &one_bins;
    one_by_one.observer = &counter;
    const sim::RunResult a = sim::run_scenario(sc, ec, by_runs);
    const sim::RunResult b = sim::run_scenario(sc, ec, one_by_one);
    REQUIRE(counter.samples == b.classical_samples);
    REQUIRE(a.classical_samples == 24001);
    CHECK(a.fused_outputs == a.classical_samples);
    CHECK(a.fused_unmatched == 0);
    CHECK(b.fused_unmatched == 0);
    REQUIRE(a.checkpoints.size() == b.checkpoints.size());
    for (std::size_t c = 0; c < a.checkpoints.size(); ++c) {
      for (int q = 0; q < sim::kQuantities; ++q) {
        INFO("checkpoint " << a.checkpoints[c].t_s << " quantity " << q);
        CHECK(a.checkpoints[c].classical[q].rms == b.checkpoints[c].classical[q].rms);
        CHECK(a.checkpoints[c].classical[q].at == b.checkpoints[c].classical[q].at);
        CHECK(a.checkpoints[c].fused[q].rms == b.checkpoints[c].fused[q].rms);
        CHECK(a.checkpoints[c].fused[q].at == b.checkpoints[c].fused[q].at);
        CHECK(a.checkpoints[c].fused[q].samples == b.checkpoints[c].fused[q].samples);
      }
    }
    CHECK(runs_bins.at == one_bins.at);
    CHECK(runs_bins.sum_sq == one_bins.sum_sq);
    CHECK(runs_bins.count == one_bins.count);
    CHECK(runs_bins.reached == one_bins.reached);
    CHECK(runs_bins.reached[119] == 1);
    CHECK(runs_bins.reached[120] == 0);
    CHECK(a.fringe.accepted == b.fringe.accepted);
    CHECK(a.final_bias_estimate == b.final_bias_estimate);
  }
}
