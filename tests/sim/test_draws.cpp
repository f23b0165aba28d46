// The Figs 3/4 draw study (sim/draws.hpp) at small N.
//
// Tolerances. With K draws the sample mean has a standard error s/sqrt(K)
// and the sample standard deviation a relative one of 1/sqrt(2(K - 1)) (a
// near-normal sample); checks are at 4 standard errors. Two independent
// standard deviations differ by a relative 1/sqrt(K) (sqrt 2 of that) at one
// standard error; the two ranges are paired draw by draw, which only makes
// their difference smaller, so 4/sqrt(K) is conservative.
#include <catch2/catch.hpp>

#include <cmath>

#include "qfusion/sim/draws.hpp"

using namespace qfusion;

namespace {

constexpr std::uint64_t kDraws = 3000;

sim::DrawStudyResult study(double range) {
  sim::DrawStudyConfig cfg{};
  cfg.seed = 7;
  cfg.draws = kDraws;
  cfg.range = range;
  return sim::run_draw_study(cfg);
}

const sim::DrawCaseResult& find(const sim::DrawStudyResult& r, bool noise, sim::DrawPrior p) {
  for (const auto& c : r.cases) {
    if (c.shot_noise == noise && c.prior == p) return c;
  }
  FAIL("case not found");
  return r.cases.front();
}

}  // namespace

TEST_CASE("draws: decisions, numerical floor and the fusion-error spread at 10 and 1000 m/s^2", "[sim][draws]") {
  const sim::DrawStudyResult r10 = study(10.0);
  const sim::DrawStudyResult r1000 = study(1000.0);
  const double k = static_cast<double>(kDraws);

  for (const sim::DrawStudyResult* r : {&r10, &r1000}) {
    REQUIRE(r->cases.size() == 6u);
    for (const auto& c : r->cases) {
      INFO("range " << r->config.range << " noise " << c.shot_noise << " prior " << sim::to_string(c.prior));
      CHECK(c.draws == kDraws);
      CHECK(c.fusion.n == c.accepted);
      std::uint64_t sum = 0;
      for (auto d : c.decisions) sum += d;
      CHECK(sum == kDraws);
      // Never a whole-fringe slip: the classical error (1.7e-3) is a
      // hundredth of half a fringe (0.195).
      CHECK(c.slips == 0u);
      if (c.prior == sim::DrawPrior::Paper) {
        CHECK(c.accepted == kDraws);  // eq 3.4 rejects nothing
      } else {
        CHECK(c.wrong == 0u);  // the P(wrong) <= 1e-6 gate
      }
      // Histogram counts add up.
      std::uint64_t h = c.fusion_hist.underflow + c.fusion_hist.overflow;
      for (auto v : c.fusion_hist.counts) h += v;
      CHECK(h == c.accepted);
    }
  }

  // Without shot noise a right (s, n) gives a back exactly, to the rounding
  // of a phase of k_eff T^2 |a| <= 16.1 |a| rad: ~ulp(phase)/(k_eff T^2).
  CHECK(find(r10, false, sim::DrawPrior::QFusionConverged).max_abs_true_error_right < 1e-14);
  CHECK(find(r1000, false, sim::DrawPrior::QFusionConverged).max_abs_true_error_right < 1e-12);

  // The prior of a fresh-start engine: sqrt(sigma_b0^2 + sigma_gm^2 + sigma_c^2),
  // sigma_b0 = 3 x the 1e-3 constant bias (engine_config, qfusion mode).
  CHECK(r10.fresh_prior_sigma == Approx(std::sqrt(9e-6 + 1e-6 + 1.4e-3 * 1.4e-3)).epsilon(1e-12));

  for (bool noise : {true, false}) {
    const auto& a = find(r10, noise, sim::DrawPrior::QFusionConverged);
    const auto& b = find(r1000, noise, sim::DrawPrior::QFusionConverged);
    // a_q - a_c = -(b_const + b_gm + w) + (a_q - a): mean -b_const, variance
    // sigma_gm^2 + sigma_w^2 (+ sigma_q^2 with shot noise).
    const double sq = noise ? r10.sigma_q : 0.0;
    const double sd = std::sqrt(1e-6 + 1.4e-3 * 1.4e-3 + sq * sq);
    for (const auto* c : {&a, &b}) {
      INFO("noise " << noise << " mean " << c->fusion.mean << " std " << c->fusion.std);
      const double n = static_cast<double>(c->accepted);
      CHECK(std::fabs(c->fusion.mean + 1e-3) < 4.0 * sd / std::sqrt(n));
      CHECK(std::fabs(c->fusion.std / sd - 1.0) < 4.0 / std::sqrt(2.0 * (n - 1.0)));
    }
    // The spread does not grow from U(+-10) to U(+-1000).
    INFO("std 10: " << a.fusion.std << ", std 1000: " << b.fusion.std);
    CHECK(std::fabs(b.fusion.std / a.fusion.std - 1.0) < 4.0 / std::sqrt(k));
    // The paper's method, wrong branches included, as well.
    const auto& pa = find(r10, noise, sim::DrawPrior::Paper);
    const auto& pb = find(r1000, noise, sim::DrawPrior::Paper);
    CHECK(std::fabs(pb.fusion.std / pa.fusion.std - 1.0) < 4.0 / std::sqrt(k));
  }
}

TEST_CASE("draws: sample statistics and histograms", "[sim][draws]") {
  const sim::SampleStats s = sim::sample_stats({3.0, 1.0, 2.0, 4.0, 5.0});
  CHECK(s.n == 5u);
  CHECK(s.mean == Approx(3.0));
  CHECK(s.std == Approx(std::sqrt(2.5)));
  CHECK(s.p01 == Approx(1.04));  // numpy: 1 + 0.04 * (2 - 1)
  CHECK(s.p99 == Approx(4.96));
  CHECK(s.min == 1.0);
  CHECK(s.max == 5.0);
  const sim::Histogram h = sim::make_histogram({-2.0, 0.0, 0.5, 1.0, 3.0}, 0.0, 1.0, 2);
  REQUIRE(h.counts.size() == 2u);
  CHECK(h.edges.size() == 3u);
  CHECK(h.counts[0] == 1u);
  CHECK(h.counts[1] == 2u);  // 0.5 and the upper edge 1.0
  CHECK(h.underflow == 1u);
  CHECK(h.overflow == 1u);
}
