// BiasFilter: exact discretisation, covariance health, Joseph update against
// the textbook form, the innovation gate, and NEES / NIS consistency.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>

#include "qfusion/core/bias_filter.hpp"
#include "qfusion/core/config.hpp"
#include "rng.hpp"
#include "stats.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
using Vec = BiasFilter::Vec;
using Mat = BiasFilter::Mat;

namespace {

Mat random_spd(Rng& rng, double scale) {
  Mat A;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) A(i, j) = rng.normal();
  Mat P = A * A.transpose() + 0.5 * Mat::Identity();
  return scale * P;
}

double rel_diff(const Mat& a, const Mat& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::fmax(b.cwiseAbs().maxCoeff(), 1e-300);
}

}  // namespace

TEST_CASE("BiasFilter reset state", "[filter]") {
  FilterConfig cfg;
  cfg.estimate_scale_factor = true;
  BiasFilter f(cfg);
  f.reset();
  CHECK(f.state().isZero(0.0));
  const Mat& P = f.covariance();
  using namespace state;
  CHECK(P(kConstBias, kConstBias) == Approx(cfg.const_bias_sigma0 * cfg.const_bias_sigma0).epsilon(1e-15));
  CHECK(P(kGmBias, kGmBias) == Approx(cfg.gm_sigma * cfg.gm_sigma).epsilon(1e-15));  // stationary GM
  CHECK(P(kScale, kScale) == Approx(cfg.scale_factor_sigma0 * cfg.scale_factor_sigma0).epsilon(1e-15));
  CHECK(P(kConstBias, kGmBias) == 0.0);
  CHECK(P(kConstBias, kScale) == 0.0);
  CHECK(P(kGmBias, kScale) == 0.0);
  CHECK(f.bias() == 0.0);
  CHECK(f.bias_variance() == Approx(P(kConstBias, kConstBias) + P(kGmBias, kGmBias)).epsilon(1e-15));
}

TEST_CASE("BiasFilter named state indices address b_c, b_gm and s", "[filter]") {
  FilterConfig cfg;
  cfg.estimate_scale_factor = true;
  BiasFilter f(cfg);
  Vec x = Vec::Zero();
  x(state::kConstBias) = 1e-3;
  x(state::kGmBias) = 2e-4;
  x(state::kScale) = 3e-5;
  Mat P = Mat::Zero();
  P(state::kConstBias, state::kConstBias) = 4e-6;
  P(state::kGmBias, state::kGmBias) = 1e-6;
  P(state::kConstBias, state::kGmBias) = P(state::kGmBias, state::kConstBias) = -5e-7;
  f.set_state(x, P);
  CHECK(f.bias() == 1e-3 + 2e-4);
  CHECK(f.scale_factor() == 3e-5);
  CHECK(f.bias_variance() == 4e-6 + 2.0 * -5e-7 + 1e-6);
  // Prediction decays only the Gauss-Markov part.
  f.predict(cfg.gm_tau_s);
  CHECK(f.state()(state::kConstBias) == 1e-3);
  CHECK(f.state()(state::kGmBias) == Approx(2e-4 * std::exp(-1.0)).epsilon(1e-12));
  CHECK(f.state()(state::kScale) == 3e-5);
  CHECK(state::flat(state::kGmBias, state::kScale) == 5);  // row-major, as checkpoints store P
}

TEST_CASE("BiasFilter predict is the exact discretisation", "[filter]") {
  FilterConfig cfg;
  cfg.estimate_scale_factor = true;
  cfg.gm_tau_s = 37.0;
  cfg.gm_sigma = 2e-3;
  BiasFilter f(cfg);
  Rng rng(51);
  for (double dt : {1e-3, 0.2, 1.0, 5.0, 37.0, 500.0}) {
    const Vec x(rng.normal(), rng.normal(), rng.normal() * 1e-3);
    const Mat P0 = random_spd(rng, 1e-6);
    f.set_state(x, P0);
    f.predict(dt);
    const double e = std::exp(-dt / cfg.gm_tau_s);
    Mat Phi = Mat::Identity();
    Phi(1, 1) = e;
    Mat Qd = Mat::Zero();
    Qd(1, 1) = cfg.gm_sigma * cfg.gm_sigma * (1.0 - std::exp(-2.0 * dt / cfg.gm_tau_s));
    const Vec x_exp = Phi * x;
    const Mat P_exp = Phi * P0 * Phi.transpose() + Qd;
    INFO("dt = " << dt);
    CHECK((f.state() - x_exp).cwiseAbs().maxCoeff() <= 1e-14 * x.cwiseAbs().maxCoeff());
    CHECK(rel_diff(f.covariance(), P_exp) <= 1e-13);
  }
  // A stationary GM variance stays stationary.
  Mat P = Mat::Zero();
  P(1, 1) = cfg.gm_sigma * cfg.gm_sigma;
  f.set_state(Vec::Zero(), P);
  for (int i = 0; i < 1000; ++i) f.predict(0.7);
  CHECK(f.covariance()(1, 1) == Approx(cfg.gm_sigma * cfg.gm_sigma).epsilon(1e-12));
}

TEST_CASE("BiasFilter Joseph update equals the textbook update when well conditioned", "[filter]") {
  FilterConfig cfg;
  cfg.estimate_scale_factor = true;
  BiasFilter f(cfg);
  Rng rng(52);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec x(rng.normal() * 1e-3, rng.normal() * 1e-3, rng.normal() * 1e-3);
    const Mat P0 = random_spd(rng, 1e-6);
    const double a = rng.uniform(-5.0, 5.0);
    const double r = std::exp(rng.uniform(std::log(1e-8), std::log(1e-5)));
    const double z = rng.normal() * 1e-3;
    f.set_state(x, P0);
    CHECK(f.measurement_prediction_variance(a) ==
          Approx((BiasFilter::RowVec(1.0, 1.0, a) * P0 * BiasFilter::RowVec(1.0, 1.0, a).transpose())(0, 0))
              .epsilon(1e-13));
    const BiasFilter::Update u = f.update(z, a, r, 0.0);
    const BiasFilter::RowVec H(1.0, 1.0, a);
    const double S = (H * P0 * H.transpose())(0, 0) + r;
    const Vec K = P0 * H.transpose() / S;
    const double y = z - (H * x)(0, 0);
    const Vec x_exp = x + K * y;
    const Mat P_exp = (Mat::Identity() - K * H) * P0;
    INFO("trial " << trial);
    REQUIRE(u.applied);
    CHECK(u.innovation == Approx(y).epsilon(1e-12).margin(1e-18));
    CHECK(u.innovation_var == Approx(S).epsilon(1e-12));
    CHECK((f.state() - x_exp).cwiseAbs().maxCoeff() <= 1e-12 * std::fmax(x_exp.cwiseAbs().maxCoeff(), 1e-6));
    CHECK(rel_diff(f.covariance(), 0.5 * (P_exp + P_exp.transpose())) <= 1e-9);
  }
}

TEST_CASE("BiasFilter covariance stays symmetric PSD over long random runs", "[filter]") {
  for (bool sf : {false, true}) {
    FilterConfig cfg;
    cfg.estimate_scale_factor = sf;
    BiasFilter f(cfg);
    f.reset();
    Rng rng(53);
    double worst_neg = 0.0;
    bool symmetric = true, finite = true;
    for (int k = 0; k < 20000; ++k) {
      f.predict(rng.uniform(0.01, 5.0));
      const double a = (k % 7 == 0) ? rng.uniform(-1000.0, 1000.0) : rng.uniform(-10.0, 10.0);
      const double r = std::exp(rng.uniform(std::log(1e-12), std::log(1e-4)));
      f.update(rng.normal() * 1e-3, a, r, (k % 3 == 0) ? 0.0 : 5.0);
      const Mat& P = f.covariance();
      if (!(P == P.transpose())) symmetric = false;
      if (!P.allFinite() || !f.state().allFinite()) finite = false;
      Eigen::SelfAdjointEigenSolver<Mat> es(P);
      const double tr = P.trace();
      worst_neg = std::fmin(worst_neg, es.eigenvalues().minCoeff() / tr);
      for (int i = 0; i < 3; ++i) REQUIRE(P(i, i) >= 0.0);
    }
    INFO("scale factor " << sf << ": most negative eigenvalue / trace " << worst_neg);
    CHECK(symmetric);
    CHECK(finite);
    CHECK(worst_neg >= -1e-9);
    if (!sf) CHECK(f.scale_factor() == 0.0);  // not estimated: never moves
  }
}

TEST_CASE("BiasFilter innovation gate rejects an outlier and leaves the state untouched", "[filter]") {
  FilterConfig cfg;
  BiasFilter f(cfg);
  f.reset();
  f.predict(1.0);
  const double S = f.measurement_prediction_variance(2.0) + 1e-6;
  const Vec x0 = f.state();
  const Mat P0 = f.covariance();
  const BiasFilter::Update out = f.update(6.0 * std::sqrt(S), 2.0, 1e-6, 5.0);
  CHECK_FALSE(out.applied);
  CHECK(out.innovation == Approx(6.0 * std::sqrt(S)).epsilon(1e-12));
  CHECK(out.innovation_var == Approx(S).epsilon(1e-12));
  CHECK(f.state() == x0);
  CHECK(f.covariance() == P0);
  const BiasFilter::Update in = f.update(4.0 * std::sqrt(S), 2.0, 1e-6, 5.0);
  CHECK(in.applied);
  CHECK(f.bias() != 0.0);
  // gate disabled: even a huge innovation is applied
  BiasFilter g(cfg);
  g.reset();
  CHECK(g.update(1.0, 0.0, 1e-6, 0.0).applied);
}

namespace {

struct Consistency {
  int dim = 0;
  std::vector<double> anees;  // per shot, averaged over runs
  double nis_sum = 0.0;
  std::size_t nis_n = 0;
};

// Truth drawn from the filter's own model: b_c ~ N(0, s0^2) constant,
// b_gm stationary GM with the exact discretisation, s ~ N(0, sf0^2),
// z = b_c + b_gm + s a + v, v ~ N(0, r).
Consistency run_mc(const FilterConfig& cfg, int runs, int shots, double r, std::uint64_t seed) {
  Rng rng(seed);
  Consistency c;
  c.dim = cfg.estimate_scale_factor ? 3 : 2;
  c.anees.assign(static_cast<std::size_t>(shots), 0.0);
  const double dt = 1.0;
  const double e = std::exp(-dt / cfg.gm_tau_s);
  const double q = cfg.gm_sigma * std::sqrt(1.0 - e * e);
  for (int run = 0; run < runs; ++run) {
    BiasFilter f(cfg);
    f.reset();
    double bc = cfg.const_bias_sigma0 * rng.normal();
    double bgm = cfg.gm_sigma * rng.normal();
    const double s = cfg.estimate_scale_factor ? cfg.scale_factor_sigma0 * rng.normal() : 0.0;
    for (int k = 0; k < shots; ++k) {
      bgm = e * bgm + q * rng.normal();
      f.predict(dt);
      const double a = cfg.estimate_scale_factor ? rng.uniform(-10.0, 10.0) : rng.uniform(-1.0, 1.0);
      const double z = bc + bgm + s * a + std::sqrt(r) * rng.normal();
      const BiasFilter::Update u = f.update(z, a, r, 0.0);
      c.nis_sum += u.innovation * u.innovation / u.innovation_var;
      ++c.nis_n;
      const Vec err = Vec(bc, bgm, s) - f.state();
      double nees;
      if (c.dim == 3) {
        nees = err.dot(f.covariance().ldlt().solve(err));
      } else {
        const Eigen::Matrix2d P2 = f.covariance().topLeftCorner<2, 2>();
        const Eigen::Vector2d e2 = err.head<2>();
        nees = e2.dot(P2.ldlt().solve(e2));
      }
      c.anees[static_cast<std::size_t>(k)] += nees / runs;
    }
  }
  return c;
}

}  // namespace

TEST_CASE("BiasFilter is consistent: NEES and NIS over a seeded Monte Carlo", "[filter][statistical]") {
  // M = 200 runs x K = 300 shots of the filter's own model (so the filter is
  // the exact Bayesian posterior and NEES ~ chi2(d), NIS ~ chi2(1)).
  //  * ANEES at a fixed shot k averages M independent chi2(d): M * ANEES ~ chi2(M d).
  //    Two-sided bounds from Wilson-Hilferty (stats.hpp) at 99 % for the last
  //    shot and 99.9 % at two earlier checkpoints (total false alarm < 1.2 %).
  //  * The innovations of a consistent filter are white, so the M K NIS values
  //    are independent: their sum ~ chi2(M K); 99 % two-sided bounds.
  // The 95 % bounds are reported (not asserted: three checks at 95 % would
  // fail a correct filter 14 % of the time).
  const int M = 200, K = 300;
  struct Setup {
    const char* name;
    bool sf;
    double tau;
  };
  for (const Setup su : {Setup{"bias only, tau 2000 s", false, 2000.0}, Setup{"bias only, tau 50 s", false, 50.0},
                         Setup{"bias + scale factor", true, 2000.0}}) {
    FilterConfig cfg;
    cfg.estimate_scale_factor = su.sf;
    cfg.gm_tau_s = su.tau;
    const Consistency c = run_mc(cfg, M, K, 1.5e-3 * 1.5e-3, 54);
    const double d = c.dim;
    const Bounds b99 = mean_chi2_bounds(M * d, d, kZ99);
    const Bounds b999 = mean_chi2_bounds(M * d, d, kZ999);
    const Bounds b95 = mean_chi2_bounds(M * d, d, kZ95);
    for (int k : {9, 99, K - 1}) {
      const double v = c.anees[static_cast<std::size_t>(k)];
      const Bounds b = (k == K - 1) ? b99 : b999;
      INFO(su.name << ": ANEES at shot " << k + 1 << " = " << v << ", bounds [" << b.lo << ", " << b.hi
                   << "], 95 % [" << b95.lo << ", " << b95.hi << "]");
      CHECK(v >= b.lo);
      CHECK(v <= b.hi);
    }
    std::size_t outside95 = 0;
    for (double v : c.anees) outside95 += (v < b95.lo || v > b95.hi) ? 1 : 0;
    const double nis = c.nis_sum / static_cast<double>(c.nis_n);
    const Bounds bn = mean_chi2_bounds(static_cast<double>(c.nis_n), 1.0, kZ99);
    INFO(su.name << ": shots with ANEES outside the 95 % band: " << outside95 << " of " << K
                 << "; average NIS " << nis << ", 99 % bounds [" << bn.lo << ", " << bn.hi << "]");
    CHECK(nis >= bn.lo);
    CHECK(nis <= bn.hi);
  }
}
