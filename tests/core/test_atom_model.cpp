// AtomModel: constants, forward/inverse round trip with a derived tolerance,
// eq 3.3 fringe numbers, and why the paper's eq 3.1 phi0 sign cannot be used.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "fringe_ref.hpp"
#include "qfusion/core/atom_model.hpp"
#include "rng.hpp"

using qfusion::core::AtomModel;
using namespace qfusion::testsupport;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

// Tolerance of the round trip a -> phi = fl(scale a + phi0) -> S -> theta -> a'.
//
//  * forward phase: fl(scale a) and + phi0 round, <= 1 eps |phi| together;
//    inverse sum s theta + (2n + (1-s)/2) pi - phi0: the product with pi and
//    two additions round (<= 1.5 eps |phi|) and pi itself is off by
//    1.2e-16 = 0.04 eps per unit of (2n+1) (<= 0.2 eps |phi|); the final
//    division by scale adds 0.5 eps relative. Total <= ~3.2 eps |phi|; we
//    allow 6 eps (|phi| + pi).
//  * fringe coordinate x = (S - offset)/C: sin within 2 ulp (<= 1 eps for
//    |x| <= 1), the products and sums of S = offset + C sin and of the
//    normalisation <= ~2 eps (1 + |offset|)/C. We allow dx = 8 eps (1 + |offset|/C).
//  * asin amplifies dx by 1/|cos theta| (the fringe slope): for
//    |cos theta| >= 2 sqrt(dx), |dtheta| <= 2 dx / |cos theta|; nearer the peak
//    (including clipping to [-1, 1]) |dtheta| <= 3 sqrt(dx), since there
//    1 - x ~ cos^2/2 and a perturbation dx moves cos by at most sqrt(6 dx).
//    Plus asin's own 2 ulp (<= 2 eps).
double roundtrip_tol(const AtomModel& m, double a) {
  const double phi = m.phase(a);
  const double c = std::fabs(std::cos(phi));
  const double dx = 8.0 * kEps * (1.0 + std::fabs(m.offset()) / m.contrast());
  const double dtheta = (c >= 2.0 * std::sqrt(dx) ? 2.0 * dx / c : 3.0 * std::sqrt(dx)) + 2.0 * kEps;
  const double dphi = 6.0 * kEps * (std::fabs(phi) + kPi);
  return (dphi + dtheta) / m.scale();
}

struct Case {
  double phi0, contrast, offset;
};

const Case kCases[] = {
    {0.0, 1.0, 0.0},  {kPi / 2, 1.0, 0.0},  {1.0, 1.0, 0.0},  {-2.5, 1.0, 0.0},  {kPi, 1.0, 0.0},
    {0.0, 0.8, 0.05}, {kPi / 2, 0.8, 0.05}, {1.0, 0.8, 0.05}, {-2.5, 0.8, 0.05}, {kPi, 0.8, 0.05},
};

std::vector<double> test_accels(std::uint64_t seed) {
  std::vector<double> v;
  const int n_grid = 100001;  // step 0.02 m/s^2, about 20 points per fringe
  for (int i = 0; i < n_grid; ++i) v.push_back(-1000.0 + 2000.0 * i / (n_grid - 1));
  for (int i = 0; i < 20001; ++i) v.push_back(-2.0 + 4.0 * i / 20000.0);  // dense near 0
  Rng rng(seed);
  for (int i = 0; i < 20000; ++i) v.push_back(rng.uniform(-1000.0, 1000.0));
  return v;
}

}  // namespace

TEST_CASE("AtomModel constants for 780 nm, T = 1 ms", "[atom]") {
  const AtomModel m(780e-9, 1e-3, 0.0, 1.0, 0.0);
  const double k_eff = 4.0 * kPi / 780e-9;
  CHECK(m.k_eff() == Approx(k_eff).epsilon(1e-14));
  CHECK(m.k_eff() == Approx(1.6110e7).epsilon(1e-4));
  CHECK(m.scale() == Approx(k_eff * 1e-6).epsilon(1e-14));
  CHECK(m.scale() == Approx(16.11).epsilon(1e-3));  // rad per m/s^2
  CHECK(m.fringe_period() == Approx(2.0 * kPi / m.scale()).epsilon(1e-14));
  CHECK(m.fringe_period() == Approx(0.39).epsilon(2e-3));  // m/s^2
  CHECK(m.half_interrogation() == 1e-3);
  const AtomModel m2(780e-9, 1e-3, 0.3, 0.8, 0.05);
  CHECK(m2.phi0() == 0.3);
  CHECK(m2.contrast() == 0.8);
  CHECK(m2.offset() == 0.05);
  CHECK(m2.phase(2.0) == Approx(m2.scale() * 2.0 + 0.3).epsilon(1e-15));
  CHECK(m2.signal(2.0) == Approx(0.05 + 0.8 * std::sin(m2.scale() * 2.0 + 0.3)).margin(1e-14));
  // normalised() clips to [-1, 1]
  CHECK(m2.normalised(0.05 + 0.8 * 1.2) == 1.0);
  CHECK(m2.normalised(0.05 - 0.8 * 1.2) == -1.0);
  CHECK(m2.normalised(0.05 + 0.8 * 0.5) == Approx(0.5).margin(1e-15));
}

TEST_CASE("AtomModel forward/inverse round trip over +-1000 m/s^2", "[atom]") {
  const std::vector<double> accels = test_accels(21);
  for (const Case& cs : kCases) {
    const AtomModel m(780e-9, 1e-3, cs.phi0, cs.contrast, cs.offset);
    double worst_ratio = 0.0, worst_a = 0.0;
    std::size_t branch_mismatch = 0, checked_branch = 0;
    for (double a : accels) {
      const double phi = m.phase(a);
      const qfusion::core::FringeCandidate d = AtomModel::decompose_phase(phi);
      const double back = m.accel(m.theta(m.signal(a)), d.branch, d.n);
      const double ratio = std::fabs(back - a) / roundtrip_tol(m, a);
      if (!(ratio <= worst_ratio)) {
        worst_ratio = ratio;
        worst_a = a;
      }
      // Away from the peaks (where both answers are right) (s, n) is unique.
      const RefDecomp r = ref_decompose(phi);
      if (r.boundary_distance > 1e-9) {
        ++checked_branch;
        if (r.branch != d.branch || r.n != d.n) ++branch_mismatch;
      }
    }
    INFO("phi0 = " << cs.phi0 << ", C = " << cs.contrast << ", offset = " << cs.offset
                   << ": worst |a' - a| / tol = " << worst_ratio << " at a = " << worst_a);
    CHECK(worst_ratio <= 1.0);
    CHECK(checked_branch > accels.size() * 9 / 10);
    CHECK(branch_mismatch == 0);
  }
}

TEST_CASE("AtomModel round trip: accuracy is lost only near the fringe peaks", "[atom]") {
  // Demonstrates the conditioning the tolerance above encodes: at mid-fringe
  // the error is a few eps |phi| / scale, at a peak (|cos theta| -> 0) asin
  // turns an O(eps) error in x into O(sqrt(eps)) in theta.
  const AtomModel m(780e-9, 1e-3, 0.0, 0.8, 0.05);
  Rng rng(22);
  double worst_mid = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double n = static_cast<double>(rng.integer(-2000, 2000));
    const double theta = rng.uniform(-0.5, 0.5);  // |cos| > 0.87
    const double a = (theta + kTwoPi * n) / m.scale();
    const qfusion::core::FringeCandidate d = AtomModel::decompose_phase(m.phase(a));
    const double back = m.accel(m.theta(m.signal(a)), d.branch, d.n);
    worst_mid = std::fmax(worst_mid, std::fabs(back - a));
  }
  // |phi| <= 2000 * 2 pi + 0.5 ~ 1.26e4: bound 6 eps |phi| + 20 eps, over scale.
  CHECK(worst_mid <= (6.0 * kEps * 1.3e4 + 20.0 * kEps) / m.scale());
}

TEST_CASE("fringe_float rounds to the paper's n_hat_1 / n_hat_2 (eq 3.3) for phi0 = 0", "[atom]") {
  const AtomModel m(780e-9, 1e-3, 0.0, 1.0, 0.0);
  Rng rng(23);
  std::size_t compared = 0;
  for (int i = 0; i < 20000; ++i) {
    const double a = rng.uniform(-1000.0, 1000.0);
    const double a_c = a + rng.normal(0.0, 0.1);
    const double theta = m.theta(m.signal(a));
    for (int s : {1, -1}) {
      const double ours = m.fringe_float(a_c, theta, s);
      const double paper = paper_eq33_nhat(a_c, theta, s, 0.0, m.scale());
      // the two real values agree to rounding error (|n| <= ~2600)
      REQUIRE(ours == Approx(paper).margin(1e-9));
      const double frac = paper - std::floor(paper);
      if (std::fabs(frac - 0.5) > 1e-6) {
        ++compared;
        REQUIRE(std::round(ours) == std::round(paper));
      }
    }
  }
  CHECK(compared > 39000);
}

TEST_CASE("fringe_float is the inverse of accel() for every phi0", "[atom]") {
  for (const Case& cs : kCases) {
    const AtomModel m(780e-9, 1e-3, cs.phi0, cs.contrast, cs.offset);
    Rng rng(24);
    for (int i = 0; i < 5000; ++i) {
      const double theta = rng.uniform(-kPi / 2, kPi / 2);
      const auto n = static_cast<std::int32_t>(rng.integer(-2500, 2500));
      for (int s : {1, -1}) {
        const double a = m.accel(theta, s, n);
        // a at |phi| <= 1.6e4: fringe_float recovers n to ~ 4 eps |phi| / 2 pi
        REQUIRE(m.fringe_float(a, theta, s) == Approx(static_cast<double>(n)).margin(1e-10));
        // and accel matches the independent formula of the header
        REQUIRE(a == Approx(ref_accel(theta, s, n, cs.phi0, m.scale())).margin(1e-12));
      }
    }
  }
}

TEST_CASE("the paper's eq 3.1 (+phi0) fails the round trip but ours holds", "[atom]") {
  const std::vector<double> accels = test_accels(25);
  SECTION("phi0 = 0: the paper's formula and ours coincide") {
    const AtomModel m(780e-9, 1e-3, 0.0, 1.0, 0.0);
    double worst = 0.0;
    for (double a : accels) {
      const auto d = AtomModel::decompose_phase(m.phase(a));
      const double theta = m.theta(m.signal(a));
      const double paper = paper_eq31_accel(theta, d.branch, d.n, 0.0, m.scale());
      worst = std::fmax(worst, std::fabs(paper - a) / roundtrip_tol(m, a));
    }
    CHECK(worst <= 1.0);
  }
  for (double phi0 : {kPi / 2, 1.0, -2.5}) {
    DYNAMIC_SECTION("phi0 = " << phi0) {
      const AtomModel m(780e-9, 1e-3, phi0, 1.0, 0.0);
      const double shift = 2.0 * phi0 / m.scale();  // paper adds phi0 where it should subtract
      std::size_t paper_ok = 0, paper_any_ok = 0, ours_ok = 0;
      double worst_shift_err = 0.0;
      for (double a : accels) {
        const auto d = AtomModel::decompose_phase(m.phase(a));
        const double theta = m.theta(m.signal(a));
        const double tol = roundtrip_tol(m, a);
        if (std::fabs(m.accel(theta, d.branch, d.n) - a) <= tol) ++ours_ok;
        const double paper = paper_eq31_accel(theta, d.branch, d.n, phi0, m.scale());
        if (std::fabs(paper - a) <= 1e3 * tol) ++paper_ok;
        worst_shift_err = std::fmax(worst_shift_err, std::fabs((paper - a) - shift) / tol);
        // Even the best (s, n) of the paper's formula misses a, except where a
        // mirror-branch candidate happens to land there.
        bool any = false;
        for (int s : {1, -1}) {
          const double nh = std::round(paper_eq33_nhat(a, theta, s, phi0, m.scale()));
          for (int dn = -2; dn <= 2; ++dn) {
            const auto nn = static_cast<std::int64_t>(nh) + dn;
            if (std::fabs(paper_eq31_accel(theta, s, nn, phi0, m.scale()) - a) <= 1e-6) any = true;
          }
        }
        if (any) ++paper_any_ok;
      }
      CHECK(ours_ok == accels.size());
      CHECK(paper_ok == 0);
      CHECK(worst_shift_err <= 2.0);  // the paper's error is exactly 2 phi0 / scale
      CHECK(paper_any_ok < accels.size() / 100);
    }
  }
}
