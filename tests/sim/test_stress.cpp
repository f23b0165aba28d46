// The field-dynamics goals on a reduced set of the stress studies (vibration
// at 200 Hz and 1 kHz, sled, scale factor with and without its state,
// jitter, fringe drift; the qfusion cases of montecarlo --study ...,
// docs/RESULTS.md):
//   1. no undetected wrong fringe;
//   2. every run's fused velocity error within 5 sigma of its own velocity
//      sigma (the consistency propagator's, fused_velocity_sigma) at every
//      checkpoint;
//   3. the fused velocity RMS at 1000 s no larger than the classical-only one;
// and the resolver's P(wrong) calibrated in every stress scenario.
//
// Run count, R = 20 runs x 1000 s per case (20,000 shots):
//   1. Before the prior carried its errors, the undetected-wrong rates were
//      1.2e-3 (vibration), 1.9e-3 (jittered sled) and 1.4e-3 per shot (100 ppm
//      without the scale-factor state): with 20,000 shots zero wrong has
//      probability e^-24 at the smallest; a rate that would give one wrong in
//      a 200-run study (5e-6) shows here with probability 0.1, which is what
//      the full studies are for.
//   2. For a consistent filter |e/sigma| > 5 has probability 5.7e-7 per
//      check: 20 runs x 4 checkpoints x 10 cases = 800 checks fail by chance
//      with probability 4.6e-4. The drift cases before the fringe estimate
//      failed this in 6 of 50 (contrast) and 35 of 50 (offset) runs.
//   3. The closest case is vibration at 200 Hz (fused/classical 0.85 over
//      200 runs; at 1 kHz, qfusion-1khz, it is 0.09: the 1 kHz goal of no
//      false lock and fused no worse than classical is this test's).
//      The ratio over R runs is that of two correlated sums of R squared
//      errors; of 10,000 random subsets of 20 of the 200 runs of seed 1,
//      2.4 % have a ratio above 1; the fixed seed's first 20 runs give 0.91.
//      Before the prior carried its errors the ratio was 16.5 (vibration),
//      so the bound separates the two by far.
// P(wrong) calibration: for the shots the resolver judged (accepted or
// refused as ambiguous) in bins of the reported p, the wrong count W is a sum
// of independent Bernoulli(p_i) under a calibrated resolver: mean E = sum p,
// variance V = sum p (1 - p). The bound is one-sided, W <= E + 4 sqrt(V) + 1:
// the prior's variance is built to contain every error (its unresolved-signal
// term is doubled, prior_error.cpp), so the resolver may over-state P(wrong)
// but must never under-state it (that is the false lock).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/study_table.hpp"

using namespace qfusion;

namespace {

constexpr std::uint64_t kRuns = 20;
constexpr std::uint64_t kSeed = 1;
constexpr double kSigmas = 5.0;

struct StressCase {
  const char* study;
  const char* name;
};
constexpr StressCase kCases[] = {
    {"vibration", "qfusion"},        {"vibration", "qfusion-1khz"},   {"sled", "qfusion"},
    {"scale-factor", "qfusion"},     {"scale-factor", "qfusion-nosf"},
    {"jitter", "qfusion-gm"},        {"jitter", "qfusion-sled"},
    {"fringe-drift", "qfusion-contrast"}, {"fringe-drift", "qfusion-offset"},
    {"fringe-drift", "qfusion-offset-neg"},
};

sim::CaseConfig find_case(const StressCase& sc) {
  const sim::StudyConfig st = sim::make_study(sc.study, kSeed, kRuns, 1000.0);
  for (const sim::CaseConfig& c : st.cases) {
    if (c.name == sc.name) return c;
  }
  FAIL("no case " << sc.name << " in study " << sc.study);
  return {};
}

// The (p_wrong, wrong) pairs of the shots the resolver judged.
class CalibrationObserver final : public sim::RunObserver {
 public:
  static constexpr int kBins = 6;
  static constexpr double kEdges[kBins + 1] = {0.0, 1e-6, 1e-3, 0.01, 0.1, 0.3, 1.0};
  double E[kBins] = {}, V[kBins] = {};
  std::uint64_t W[kBins] = {}, N[kBins] = {};

  void on_shot(const sim::ShotRecord& rec) override {
    const hal::ShotStatus& st = *rec.status;
    if (rec.truth == nullptr || st.branch == 0) return;
    if (st.decision != hal::ShotDecision::Accepted && st.decision != hal::ShotDecision::RejectedAmbiguous) return;
    const sim::ChannelTruth& ct = rec.truth->ch[0];
    const bool wrong = st.branch != ct.branch || st.fringe != ct.n;
    const double p = st.p_wrong;
    int b = 0;
    while (b < kBins - 1 && p >= kEdges[b + 1]) ++b;
    ++N[b];
    E[b] += p;
    V[b] += p * (1.0 - p);
    W[b] += wrong ? 1u : 0u;
  }
};

}  // namespace

TEST_CASE("stress studies: no undetected wrong fringe, every run within 5 sigma, fused no worse than classical",
          "[sim][stress]") {
  for (const StressCase& sc : kCases) {
    const sim::CaseConfig c = find_case(sc);
    REQUIRE(c.engine.mode == core::Mode::QFusion);
    sim::CampaignOptions opt;
    opt.runs = kRuns;
    opt.threads = 2;
    opt.bin_s = 10.0;
    opt.predict = true;
    const double checkpoints[] = {10.0, 100.0, 500.0, 1000.0};
    std::uint64_t outside = 0, checks = 0;
    double worst = 0.0;
    opt.on_run = [&](std::uint64_t run, const sim::RunBins& b, std::span<const double> pred) {
      for (double t : checkpoints) {
        const auto bin = static_cast<std::size_t>(std::llround(t / opt.bin_s)) - 1;
        if (bin >= b.bins || b.reached[bin] == 0) continue;
        const double e = b.at[bin * sim::RunBins::kAtFields + sim::RunBins::kFusedV];
        const double sigma = sim::run_velocity_sigma(pred, bin);
        ++checks;
        const double z = sigma > 0.0 ? std::fabs(e) / sigma : 1e300;
        if (z > worst) worst = z;
        if (!(z <= kSigmas)) {
          ++outside;
          UNSCOPED_INFO(sc.study << "/" << sc.name << " run " << run << " t = " << t << " s: |e| = " << std::fabs(e)
                                 << ", sigma = " << sigma);
        }
      }
    };
    const sim::CampaignResult r = sim::run_campaign(c, opt);
    const std::size_t last = r.bin_at(1000.0);
    const double v_classical = r.rms_at(last, sim::RunBins::kClassicalV);
    const double v_fused = r.rms_at(last, sim::RunBins::kFusedV);
    INFO(sc.study << "/" << sc.name << ": undetected wrong " << r.fringes.undetected_wrong << " of "
                  << r.fringes.shots << " shots; worst |e|/sigma " << worst << " over " << checks
                  << " checks; v RMS at 1000 s fused " << v_fused << ", classical " << v_classical);
    CHECK(r.engine_refused == 0);
    CHECK(r.fringes.shots == kRuns * 1000);
    CHECK(r.fringes.undetected_wrong == 0);
    CHECK(checks == kRuns * 4);
    CHECK(outside == 0);
    CHECK(v_fused <= v_classical);
  }
}

TEST_CASE("stress studies: the resolver never under-states P(wrong)", "[sim][stress][statistical]") {
  for (const StressCase& sc : kCases) {
    const sim::CaseConfig c = find_case(sc);
    CalibrationObserver obs;
    for (std::uint64_t run = 0; run < kRuns / 4; ++run) {
      std::unique_ptr<sim::Scenario> s = sim::make_scenario(c, run);
      sim::RunOptions ro;
      ro.checkpoints_s = {};
      ro.observer = &obs;
      ro.sample_callbacks = false;
      ro.faults = c.faults;
      sim::run_scenario(*s, c.engine, ro);
    }
    std::uint64_t judged = 0;
    for (int b = 0; b < CalibrationObserver::kBins; ++b) {
      judged += obs.N[b];
      INFO(sc.study << "/" << sc.name << " bin [" << CalibrationObserver::kEdges[b] << ", "
                    << CalibrationObserver::kEdges[b + 1] << "): n = " << obs.N[b] << ", wrong " << obs.W[b]
                    << ", predicted " << obs.E[b] << " +- " << std::sqrt(obs.V[b]));
      CHECK(static_cast<double>(obs.W[b]) <= obs.E[b] + 4.0 * std::sqrt(obs.V[b]) + 1.0);
    }
    INFO(sc.study << "/" << sc.name << ": " << judged << " shots judged");
    CHECK(judged > 1000);
  }
}
