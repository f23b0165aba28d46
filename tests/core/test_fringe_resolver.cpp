// FringeResolver: exact resolution without noise, success rate against the
// analytic probability, calibration of p_wrong, the gates, and the
// measurement variance of each noise model.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "fringe_ref.hpp"
#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "rng.hpp"
#include "stats.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
using qfusion::hal::ShotDecision;

namespace {

const AtomModel kModel(780e-9, 1e-3, 0.0, 1.0, 0.0);

FringeResolver make(Mode mode, const ResolverConfig& rc = ResolverConfig{},
                    const QuantumNoiseConfig& qn = QuantumNoiseConfig{}, const AtomModel& m = kModel) {
  return FringeResolver(m, mode, qn, rc, 1e4);
}

// Distances from a branch s = +1 candidate at fringe angle theta to the
// nearest candidates of the other branch above (d_plus) and below (d_minus):
// phases pi - theta + 2 pi n and pi - theta + 2 pi (n - 1) against theta + 2 pi n.
double d_plus(double theta, double scale) { return (kPi - 2.0 * theta) / scale; }
double d_minus(double theta, double scale) { return (kPi + 2.0 * theta) / scale; }

}  // namespace

TEST_CASE("resolver picks the exact (s, n) without noise when the prior is close", "[resolver]") {
  Rng rng(31);
  ResolverConfig rc;
  const FringeResolver paper = make(Mode::Paper, rc);
  const FringeResolver qf = make(Mode::QFusion, rc);
  std::size_t trials = 0;
  for (int i = 0; i < 20000; ++i) {
    const double a = rng.uniform(-1000.0, 1000.0);
    const double phi = kModel.phase(a);
    const RefDecomp truth = ref_decompose(phi);
    const double theta_true = std::asin(std::sin(phi));
    if (std::fabs(std::cos(phi)) < 0.1) continue;  // near a peak (s, n) is ill-defined
    ++trials;
    // Distances to the neighbouring wrong candidates, on either side.
    double up = d_plus(theta_true, kModel.scale()), down = d_minus(theta_true, kModel.scale());
    if (truth.branch == -1) std::swap(up, down);  // mirror branch: neighbours swap sides
    const double signal = kModel.signal(a);
    {
      // Paper mode: nearest candidate, correct for any prior error inside the
      // half-distances to the neighbours.
      const double u = rng.uniform(-0.98, 0.98);
      const double err = u > 0 ? 0.5 * u * up : 0.5 * u * down;
      const Resolution r = paper.resolve(signal, 1e4, a + err, 1e-4);
      INFO("paper mode, a = " << a << ", prior error " << err);
      REQUIRE(r.decision == ShotDecision::Accepted);
      REQUIRE(static_cast<int>(r.branch) == truth.branch);
      REQUIRE(r.n == truth.n);
      REQUIRE(r.a_q == Approx(a).margin(1e-9));
    }
    {
      // QFusion mode: prior sigma a twelfth of the closest spacing, prior
      // error within 3 sigma: P(wrong) ~ Phi(-6) << 1e-6 and the residual is
      // < 5 sigma, so the shot must be accepted with the right fringe.
      const double sigma = std::fmin(up, down) / 12.0;
      const double err = rng.uniform(-3.0, 3.0) * sigma;
      const Resolution r = qf.resolve(signal, 1e4, a + err, sigma * sigma);
      INFO("qfusion mode, a = " << a << ", prior error " << err << ", sigma " << sigma);
      REQUIRE(r.decision == ShotDecision::Accepted);
      REQUIRE(static_cast<int>(r.branch) == truth.branch);
      REQUIRE(r.n == truth.n);
      REQUIRE(r.a_q == Approx(a).margin(1e-9));
      REQUIRE(r.residual == Approx(r.a_q - (a + err)).margin(1e-12));
      REQUIRE(r.p_wrong <= rc.max_p_wrong);
    }
  }
  CHECK(trials > 15000);
}

TEST_CASE("paper mode success rate matches the analytic probability", "[resolver][statistical]") {
  // Noise-free shot at fringe angle theta (branch +1), prior a_c = a + N(0, sigma^2).
  // The candidates nearest a are the other branch at a + d+ and a - d-
  // (d+- = (pi -+ 2 theta) / scale), then a +- one period. The nearest-
  // candidate rule is right iff the prior error e is in (-d-/2, d+/2):
  //   P = Phi(d+ / (2 sigma)) - Phi(-d- / (2 sigma)).
  // Over N independent trials the success count is Binomial(N, P); we accept
  // |rate - P| <= 4 sqrt(P (1 - P) / N) (two-sided 4-sigma: 6e-5 false alarm).
  const FringeResolver paper = make(Mode::Paper);
  const int N = 20000;
  struct Case {
    double theta, sigma;
  };
  for (const Case cs : {Case{0.9, 0.05}, Case{0.9, 0.1}, Case{-0.4, 0.1}, Case{1.2, 0.03}}) {
    Rng rng(32);
    const double dp = d_plus(cs.theta, kModel.scale());
    const double dmn = d_minus(cs.theta, kModel.scale());
    const double p = normal_cdf(dp / (2.0 * cs.sigma)) - normal_cdf(-dmn / (2.0 * cs.sigma));
    int ok = 0;
    for (int i = 0; i < N; ++i) {
      const auto n = static_cast<std::int32_t>(rng.integer(-2000, 2000));
      const double a = (cs.theta + kTwoPi * n) / kModel.scale();
      const double prior = a + rng.normal(0.0, cs.sigma);
      const Resolution r = paper.resolve(kModel.signal(a), 1e4, prior, cs.sigma * cs.sigma);
      if (r.branch == 1 && r.n == n) ++ok;
    }
    const double rate = static_cast<double>(ok) / N;
    const double tol = 4.0 * std::sqrt(p * (1.0 - p) / N);
    INFO("theta = " << cs.theta << ", sigma = " << cs.sigma << ": analytic P = " << p
                    << ", Monte Carlo " << rate << ", tolerance " << tol);
    CHECK(p < 0.95);  // the test is informative only if P is not ~1
    CHECK(std::fabs(rate - p) <= tol);
  }
}

TEST_CASE("qfusion p_wrong is calibrated", "[resolver][statistical]") {
  // a ~ U(-100, 100) (flat over ~500 fringes), shot with acceleration noise
  // sigma_q, prior a + N(0, sigma_p^2) with sigma_p log-uniform. Under this
  // flat prior the chosen (s, n) is wrong with probability exactly the
  // posterior mass of the other candidates, which is what p_wrong claims.
  // For a bin of trials with reported p_i the wrong count W is a sum of
  // independent Bernoulli(p_i): mean E = sum p_i, variance V = sum p_i (1 - p_i);
  // we accept |W - E| <= 4 sqrt(V) + 1 (4 sigma, +1 for discreteness).
  ResolverConfig rc;
  rc.max_p_wrong = 0.49;     // report, do not gate
  rc.residual_sigma = 1e9;   // no residual check
  rc.min_slope = 0.05;
  const FringeResolver qf = make(Mode::QFusion, rc);
  const double sigma_q = 1.0 / (kModel.scale() * 100.0);  // 1/(k T^2 sqrt(1e4))
  const double edges[] = {0.0, 1e-3, 0.01, 0.05, 0.15, 0.3, 0.5};
  constexpr int kBins = 6;
  double E[kBins] = {}, V[kBins] = {};
  int W[kBins] = {}, Nb[kBins] = {};
  Rng rng(33);
  int used = 0, rejected = 0;
  double e_all = 0.0, v_all = 0.0;
  int w_all = 0;
  for (int i = 0; i < 20000; ++i) {
    const double a = rng.uniform(-100.0, 100.0);
    const double a_shot = a + rng.normal(0.0, sigma_q);
    const double phi = kModel.phase(a_shot);
    if (std::fabs(std::cos(phi)) < 0.1) continue;
    const double sp = std::exp(rng.uniform(std::log(0.01), std::log(0.1)));
    const double prior = a + rng.normal(0.0, sp);
    const Resolution r = qf.resolve(kModel.signal(a_shot), 1e4, prior, sp * sp);
    if (r.decision != ShotDecision::Accepted) {
      ++rejected;
      continue;
    }
    ++used;
    const RefDecomp truth = ref_decompose(phi);
    const bool wrong = !(static_cast<int>(r.branch) == truth.branch && r.n == truth.n);
    const double p = r.p_wrong;
    REQUIRE(p >= 0.0);
    REQUIRE(p <= 0.49);
    int b = 0;
    while (b < kBins - 1 && p >= edges[b + 1]) ++b;
    ++Nb[b];
    E[b] += p;
    V[b] += p * (1.0 - p);
    W[b] += wrong ? 1 : 0;
    e_all += p;
    v_all += p * (1.0 - p);
    w_all += wrong ? 1 : 0;
  }
  INFO("used " << used << " trials, " << rejected << " rejected (p_wrong > 0.49)");
  CHECK(used > 15000);
  int populated = 0;
  for (int b = 0; b < kBins; ++b) {
    INFO("bin [" << edges[b] << ", " << edges[b + 1] << "): n = " << Nb[b] << ", wrong " << W[b]
                 << ", predicted " << E[b] << " +- " << std::sqrt(V[b]));
    if (Nb[b] >= 50) ++populated;
    CHECK(std::fabs(W[b] - E[b]) <= 4.0 * std::sqrt(V[b]) + 1.0);
  }
  CHECK(populated >= 5);
  INFO("all: wrong " << w_all << ", predicted " << e_all);
  CHECK(std::fabs(w_all - e_all) <= 4.0 * std::sqrt(v_all) + 1.0);
}

TEST_CASE("qfusion gate: rejects exactly when p_wrong > max_p_wrong", "[resolver]") {
  ResolverConfig rc;
  rc.max_p_wrong = 0.01;
  rc.residual_sigma = 1e9;
  const FringeResolver qf = make(Mode::QFusion, rc);
  Rng rng(34);
  int acc = 0, rej = 0, wrong_acc = 0;
  double e_acc = 0.0, v_acc = 0.0;
  for (int i = 0; i < 10000; ++i) {
    const double a = rng.uniform(-100.0, 100.0);
    const double phi = kModel.phase(a);
    if (std::fabs(std::cos(phi)) < 0.2) continue;
    const double sp = rng.uniform(0.005, 0.06);
    const double prior = a + rng.normal(0.0, sp);
    const Resolution r = qf.resolve(kModel.signal(a), 1e4, prior, sp * sp);
    INFO("a = " << a << ", sigma_p = " << sp << ", p_wrong = " << r.p_wrong);
    if (r.p_wrong > rc.max_p_wrong) {
      REQUIRE(r.decision == ShotDecision::RejectedAmbiguous);
      ++rej;
    } else {
      REQUIRE(r.decision == ShotDecision::Accepted);
      ++acc;
      const RefDecomp t = ref_decompose(phi);
      if (!(static_cast<int>(r.branch) == t.branch && r.n == t.n)) ++wrong_acc;
      e_acc += r.p_wrong;
      v_acc += r.p_wrong * (1.0 - r.p_wrong);
    }
  }
  CHECK(acc > 1000);
  CHECK(rej > 1000);
  // Accepted shots are wrong no more often than their p_wrong says (<= 1 % each).
  INFO("accepted " << acc << ", wrong " << wrong_acc << ", predicted " << e_acc);
  CHECK(wrong_acc <= e_acc + 4.0 * std::sqrt(v_acc) + 1.0);
}

TEST_CASE("qfusion residual check rejects a prior off by many sigma", "[resolver]") {
  // Mid-fringe shot (theta = 0.1): neighbours at ~0.18 m/s^2, so a prior 1e-2
  // off still selects the true candidate with P(wrong) ~ 0 (85 sigma to the
  // next); the residual |a_q - a_p| = 1e-2 is 10 prior sigma (8.5 sigma of
  // sqrt(sigma_p^2 + sigma_q^2)) > 5: RejectedResidual. 2e-3 off: accepted.
  const FringeResolver qf = make(Mode::QFusion);
  const double a = (0.1 + kTwoPi * 37.0) / kModel.scale();
  const double sp = 1e-3;
  const Resolution bad = qf.resolve(kModel.signal(a), 1e4, a + 1e-2, sp * sp);
  CHECK(bad.decision == ShotDecision::RejectedResidual);
  CHECK(bad.residual == Approx(-1e-2).margin(1e-9));
  CHECK(bad.p_wrong < 1e-6);
  const Resolution bad2 = qf.resolve(kModel.signal(a), 1e4, a - 1e-2, sp * sp);
  CHECK(bad2.decision == ShotDecision::RejectedResidual);
  const Resolution good = qf.resolve(kModel.signal(a), 1e4, a + 2e-3, sp * sp);
  CHECK(good.decision == ShotDecision::Accepted);
  CHECK(good.n == 37);
  CHECK(good.branch == 1);
  CHECK(good.a_q == Approx(a).margin(1e-10));
}

TEST_CASE("qfusion refuses near-peak shots as RejectedLowSlope", "[resolver]") {
  ResolverConfig rc;  // min_slope 0.05
  const FringeResolver qf = make(Mode::QFusion, rc);
  for (double c : {0.0, 0.01, 0.03, 0.049}) {
    for (int side : {1, -1}) {
      const double theta = side * std::acos(c);  // |cos theta| = c, next to +-pi/2
      const double a = (theta + kTwoPi * 12.0) / kModel.scale();
      const Resolution r = qf.resolve(kModel.signal(a), 1e4, a, 1e-10);
      INFO("|cos theta| = " << c << ", side " << side);
      CHECK(r.decision == ShotDecision::RejectedLowSlope);
    }
  }
  // Just above the threshold with a tight prior (branches 2 * 0.07 / scale =
  // 8.7e-3 apart, prior sigma 1e-4: 43 sigma) the shot is used.
  const double theta = std::acos(0.07);
  const double a = (theta + kTwoPi * 12.0) / kModel.scale();
  const Resolution r = qf.resolve(kModel.signal(a), 1e4, a, 1e-8);
  CHECK(r.decision == ShotDecision::Accepted);
  CHECK(r.n == 12);
  CHECK(r.branch == 1);
}

TEST_CASE("qfusion refuses a prior too wide to search and bad readouts", "[resolver]") {
  const FringeResolver qf = make(Mode::QFusion);
  const double a = (0.2 + kTwoPi * 5.0) / kModel.scale();
  // 8 sigma on each side must fit in kMaxHalfWidth fringes: sigma = 1 m/s^2 does not.
  const Resolution wide = qf.resolve(kModel.signal(a), 1e4, a, 1.0);
  CHECK(wide.decision == ShotDecision::RejectedPriorTooWide);
  const Resolution nan = qf.resolve(std::numeric_limits<double>::quiet_NaN(), 1e4, a, 1e-6);
  CHECK(nan.decision == ShotDecision::RejectedBadReadout);
  const Resolution bad_prior = qf.resolve(kModel.signal(a), 1e4, std::numeric_limits<double>::infinity(), 1e-6);
  CHECK(bad_prior.decision != ShotDecision::Accepted);
  // (|S/N| > 1.5 and atoms < 1 are engine-level checks, see test_engine_shots.cpp)
  // atoms <= 0 uses the nominal (header), so the shot is fine.
  const Resolution nominal = qf.resolve(kModel.signal(a), 0.0, a, 1e-6);
  CHECK(nominal.decision == ShotDecision::Accepted);
  CHECK(nominal.var_q == Approx(qf.measurement_variance(kModel.signal(a), 1e4)).epsilon(1e-12));
}

TEST_CASE("measurement_variance follows the configured noise model", "[resolver]") {
  const double scale = kModel.scale();
  const double signals[] = {-0.95, -0.5, 0.0, 0.3, 0.7, 0.99};
  SECTION("acceleration, formula sigma = 1/(k_eff T^2 sqrt N) = 6.2e-4") {
    const QuantumNoiseConfig qn{};  // Acceleration, Formula
    const FringeResolver r = make(Mode::QFusion, ResolverConfig{}, qn);
    const double expect = 1.0 / (scale * scale * 1e4);
    CHECK(std::sqrt(expect) == Approx(6.2e-4).epsilon(2e-3));
    for (double s : signals) CHECK(r.measurement_variance(s, 1e4) == Approx(expect).epsilon(1e-12));
    CHECK(r.measurement_variance(0.1, 2.5e3) == Approx(4.0 * expect).epsilon(1e-12));  // 1/N
    CHECK(r.measurement_variance(0.1, 0.0) == Approx(expect).epsilon(1e-12));        // nominal N
    CHECK(paper_sigma_q(kModel, qn, 1e4) == Approx(std::sqrt(expect)).epsilon(1e-12));
  }
  SECTION("acceleration, the paper's stated 3.1e-4") {
    QuantumNoiseConfig qn{};
    qn.sigma_choice = SigmaChoice::Paper;
    const FringeResolver r = make(Mode::QFusion, ResolverConfig{}, qn);
    for (double s : signals) CHECK(r.measurement_variance(s, 1e4) == Approx(3.1e-4 * 3.1e-4).epsilon(1e-12));
    CHECK(paper_sigma_q(kModel, qn, 1e4) == Approx(3.1e-4).epsilon(1e-12));
  }
  SECTION("projection with contrast 1: 1/(N scale^2) wherever the shot sits") {
    QuantumNoiseConfig qn{};
    qn.model = QuantumNoise::Projection;
    const FringeResolver r = make(Mode::QFusion, ResolverConfig{}, qn);
    const double expect = 1.0 / (1e4 * scale * scale);
    for (double s : signals) CHECK(r.measurement_variance(s, 1e4) == Approx(expect).epsilon(1e-9));
  }
  SECTION("projection with contrast 0.8, offset 0.05 (docs/method.md formula)") {
    QuantumNoiseConfig qn{};
    qn.model = QuantumNoise::Projection;
    const AtomModel m(780e-9, 1e-3, 0.0, 0.8, 0.05);
    const FringeResolver r = make(Mode::QFusion, ResolverConfig{}, qn, m);
    for (double x : {-0.9, -0.3, 0.0, 0.5, 0.95}) {
      const double y = 0.05 + 0.8 * x;
      const double expect = (1.0 - y * y) / (1e4 * 0.64 * (1.0 - x * x)) / (scale * scale);
      CHECK(r.measurement_variance(y, 1e4) == Approx(expect).epsilon(1e-9));
    }
  }
  SECTION("detection noise grows as 1/cos^2 theta") {
    QuantumNoiseConfig qn{};
    qn.model = QuantumNoise::Detection;
    qn.detection_sigma = 0.01;
    const FringeResolver r = make(Mode::QFusion, ResolverConfig{}, qn);
    const double at0 = r.measurement_variance(0.0, 1e4);
    CHECK(at0 == Approx(1e-4 / (scale * scale)).epsilon(1e-9));
    for (double x : {-0.99, -0.6, 0.25, 0.5, 0.9, 0.99}) {
      CHECK(r.measurement_variance(x, 1e4) / at0 == Approx(1.0 / (1.0 - x * x)).epsilon(1e-9));
    }
  }
}
