// Monte Carlo cases that carry faults (CaseConfig::faults), and the per-run
// velocity sigma that --keep-runs writes (run_velocity_sigma).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/montecarlo.hpp"

using namespace qfusion;

namespace {

sim::CaseConfig qfusion_case(double duration) {
  sim::StudyConfig st = sim::make_study("figs6-8", 11, 1, duration);
  return st.cases[1];
}

// Every run's bins, kept through on_run.
struct Kept {
  std::vector<sim::RunBins> bins;
  std::vector<std::vector<double>> pred;
};

sim::CampaignResult run_kept(const sim::CaseConfig& c, std::uint64_t runs, bool predict, Kept& kept) {
  sim::CampaignOptions opt;
  opt.runs = runs;
  opt.threads = 2;
  opt.predict = predict;
  opt.on_run = [&kept](std::uint64_t run, const sim::RunBins& b, std::span<const double> pred) {
    REQUIRE(run == kept.bins.size());  // in run-index order
    kept.bins.push_back(b);
    kept.pred.emplace_back(pred.begin(), pred.end());
  };
  return sim::run_campaign(c, opt);
}

}  // namespace

// The campaign's ms_pred is (1/R) sum_r sigma_r^2 over the same per-run
// variances on_run gets, so the per-run sigmas squared must average back to
// it (summed in run order, like the campaign: equal to rounding).
TEST_CASE("the per-run velocity sigma is the root of the run's propagated variance", "[sim][montecarlo][keep-runs]") {
  constexpr std::size_t kRuns = 4;
  Kept kept;
  const sim::CampaignResult r = run_kept(qfusion_case(60.0), kRuns, true, kept);
  REQUIRE(kept.bins.size() == kRuns);
  REQUIRE(r.bins == 60);
  for (std::size_t b = 0; b < r.bins; ++b) {
    double sum_sq = 0.0;
    for (std::size_t run = 0; run < kRuns; ++run) {
      const std::vector<double>& pred = kept.pred[run];
      REQUIRE(pred.size() == r.bins * sim::kPredFields);
      const double s = sim::run_velocity_sigma(pred, b);
      INFO("bin " << b << " run " << run << " sigma " << s);
      REQUIRE(std::isfinite(s));
      REQUIRE(s > 0.0);
      CHECK(s == std::sqrt(pred[b * sim::kPredFields + sim::kPredVelocity]));
      sum_sq += s * s;
    }
    CHECK(std::sqrt(sum_sq / static_cast<double>(kRuns)) == Approx(r.rms_pred(b, sim::kPredVelocity)).epsilon(1e-12));
  }
  // Aided, the sigma stays far below the unaided growth (sigma_b0 t = 0.6 m/s
  // at 60 s for sigma_b0 = 1e-2 m/s^2), and it grows between shots.
  CHECK(sim::run_velocity_sigma(kept.pred[0], 59) < 0.1);
  // Without the propagator there is no sigma: 0, and past the end too.
  Kept none;
  (void)run_kept(qfusion_case(20.0), 1, false, none);
  CHECK(sim::run_velocity_sigma(none.pred[0], 5) == 0.0);
  CHECK(sim::run_velocity_sigma(kept.pred[0], r.bins) == 0.0);
}

// A fault that never acts (it starts after the run) sends the run through
// the injector path with the readings unchanged: every bin, sigma and
// fringe count must be bit-identical to the direct path's.
TEST_CASE("a case through the fault injector with an idle fault equals the direct run", "[sim][montecarlo][faults]") {
  const sim::CaseConfig direct = qfusion_case(50.0);
  sim::CaseConfig idle = direct;
  sim::FaultSpec f = sim::default_spec(sim::FaultKind::OffsetDrift);
  f.t_s = 1e6;
  idle.faults.push_back(f);
  Kept a, b;
  const sim::CampaignResult ra = run_kept(direct, 3, true, a);
  const sim::CampaignResult rb = run_kept(idle, 3, true, b);
  REQUIRE(rb.fused_unmatched == 0);
  CHECK(ra.classical_samples == rb.classical_samples);
  CHECK(ra.fringes.shots == rb.fringes.shots);
  CHECK(ra.fringes.accepted == rb.fringes.accepted);
  for (std::size_t run = 0; run < 3; ++run) {
    CHECK(a.bins[run].at == b.bins[run].at);
    CHECK(a.bins[run].sum_sq == b.bins[run].sum_sq);
    CHECK(a.pred[run] == b.pred[run]);
  }
}

// An active drift changes what the engine reads from the atom sensor, not
// the classical samples nor the truth: the classical-only errors stay
// bit-identical, the shots are the same ones, the fused errors move.
TEST_CASE("a fringe drift changes the fused solution only", "[sim][montecarlo][faults]") {
  const sim::CaseConfig clean = qfusion_case(200.0);
  sim::CaseConfig drift = clean;
  sim::FaultSpec f = sim::default_spec(sim::FaultKind::OffsetDrift);
  f.dur_s = 200.0;
  drift.faults.push_back(f);
  Kept a, b;
  const sim::CampaignResult ra = run_kept(clean, 2, false, a);
  const sim::CampaignResult rb = run_kept(drift, 2, false, b);
  REQUIRE(rb.fused_unmatched == 0);
  CHECK(ra.fringes.shots == rb.fringes.shots);
  bool fused_moved = false;
  for (std::size_t run = 0; run < 2; ++run) {
    for (std::size_t k = 0; k < ra.bins; ++k) {
      const double* x = &a.bins[run].at[k * sim::RunBins::kAtFields];
      const double* y = &b.bins[run].at[k * sim::RunBins::kAtFields];
      REQUIRE(x[sim::RunBins::kClassicalV] == y[sim::RunBins::kClassicalV]);
      REQUIRE(x[sim::RunBins::kClassicalP] == y[sim::RunBins::kClassicalP]);
      fused_moved = fused_moved || x[sim::RunBins::kFusedV] != y[sim::RunBins::kFusedV];
    }
  }
  CHECK(fused_moved);
}
