// Fringe re-acquisition: the shared candidate enumeration, the suspect-prior
// rule, and the bias search on runs of refused shots built from a known
// bias offset (found) and from readings that fit no single offset (not).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "qfusion/core/fringe_reacquisition.hpp"
#include "rng.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;

namespace {

const AtomModel kModel(780e-9, 1e-3, 0.0, 1.0, 0.0);

struct Setup {
  ResolverConfig rc;
  FringeResolver resolvers[kMaxChannels];
  Setup() {
    for (auto& r : resolvers) r = FringeResolver(kModel, Mode::QFusion, QuantumNoiseConfig{}, rc, 1e4);
  }
};

// A refused shot of true acceleration a seen by a classical sensor whose
// bias is `bias` (scale factor 0): a_c = a + bias, signal noise-free.
RefusedShot refused(double a, double bias) {
  RefusedShot r;
  r.a_c_raw = a + bias;
  r.var_c = 1e-8;
  r.signal = kModel.signal(a);
  r.atoms = 1e4;
  r.channel = 0;
  return r;
}

}  // namespace

TEST_CASE("candidate enumeration: both branches, n around n_hat, in order", "[reacquisition]") {
  const double a_true = 3.3;
  const double theta = kModel.theta(kModel.signal(a_true));
  std::vector<int> branches;
  std::vector<std::int32_t> ns;
  std::vector<double> accels;
  FringeResolver::for_each_candidate(kModel, a_true, theta, 2, [&](int s, std::int32_t n, double a) {
    branches.push_back(s);
    ns.push_back(n);
    accels.push_back(a);
  });
  REQUIRE(accels.size() == 10u);
  for (std::size_t i = 0; i < 10; ++i) {
    CHECK(branches[i] == (i < 5 ? 1 : -1));
    if (i % 5 != 0) CHECK(ns[i] == ns[i - 1] + 1);
    CHECK(accels[i] == kModel.accel(theta, branches[i], ns[i]));
  }
  // The candidate of the true (s, n) sits in the middle of its branch.
  const FringeCandidate truth = AtomModel::decompose_phase(kModel.phase(a_true));
  const std::size_t mid = truth.branch > 0 ? 2 : 7;
  CHECK(ns[mid] == truth.n);
  CHECK(accels[mid] == Approx(a_true).margin(1e-9));
}

TEST_CASE("suspect-prior rule: from the 2nd refusal, fits are refused until kVindicate in a row", "[reacquisition]") {
  Setup su;
  FringeReacquisition r(Mode::QFusion, su.rc);
  REQUIRE(r.enabled());
  double bias = 0.0;
  CHECK_FALSE(r.refuse_fit());  // no refusals yet
  r.on_refusal();
  r.add(refused(1.0, 0.1), 0.0, 0.0, su.resolvers, bias);
  CHECK_FALSE(r.refuse_fit());  // one refusal is noise
  r.on_refusal();
  r.add(refused(2.0, 0.1), 0.0, 0.0, su.resolvers, bias);
  REQUIRE(r.streak() == 2);
  for (int i = 1; i < FringeReacquisition::kVindicate; ++i) CHECK(r.refuse_fit());
  CHECK_FALSE(r.refuse_fit());  // the kVindicate-th fit in a row clears the prior
  CHECK(r.streak() == 0);

  SECTION("a refusal in between restarts the count of fits") {
    r.on_refusal();
    r.add(refused(1.0, 0.1), 0.0, 0.0, su.resolvers, bias);
    r.on_refusal();
    r.add(refused(2.0, 0.1), 0.0, 0.0, su.resolvers, bias);
    CHECK(r.refuse_fit());
    r.on_refusal();
    r.add(refused(3.0, 0.1), 0.0, 0.0, su.resolvers, bias);
    for (int i = 1; i < FringeReacquisition::kVindicate; ++i) CHECK(r.refuse_fit());
    CHECK_FALSE(r.refuse_fit());
  }
  SECTION("off in paper mode, with reacquire_after 0, and while re-acquiring") {
    CHECK_FALSE(FringeReacquisition(Mode::Paper, su.rc).enabled());
    ResolverConfig off = su.rc;
    off.reacquire_after = 0;
    CHECK_FALSE(FringeReacquisition(Mode::QFusion, off).enabled());
    FringeReacquisition busy(Mode::QFusion, su.rc);
    busy.add(refused(1.0, 0.1), 0.0, 0.0, su.resolvers, bias);
    busy.add(refused(2.0, 0.1), 0.0, 0.0, su.resolvers, bias);
    busy.begin();
    CHECK_FALSE(busy.refuse_fit());
    busy.on_accepted();
    CHECK_FALSE(busy.reacquiring());
    CHECK(busy.streak() == 0);
  }
}

TEST_CASE("bias search finds the offset under which the whole run fits a fringe", "[reacquisition]") {
  Setup su;
  const double b0 = 0.002;     // the filter's (wrong) estimate
  const double b_true = 0.09;  // the sensor's bias now: 0.088 away, within reacquire_range 0.15
  FringeReacquisition r(Mode::QFusion, su.rc);
  Rng rng(41);
  double bias = 0.0;
  bool found = false;
  for (int k = 0; k < su.rc.reacquire_after; ++k) {
    r.on_refusal();
    found = r.add(refused(rng.uniform(-5.0, 5.0), b_true), b0, 0.0, su.resolvers, bias);
    if (k + 1 < su.rc.reacquire_after) REQUIRE_FALSE(found);
  }
  REQUIRE(found);
  CHECK(bias == Approx(b_true).margin(1e-9));
  CHECK(r.reacquiring());
  CHECK(r.streak() == 0);
}

TEST_CASE("bias search refuses a run that fits no single offset and slides the window", "[reacquisition]") {
  Setup su;
  FringeReacquisition r(Mode::QFusion, su.rc);
  Rng rng(42);
  double bias = 0.0;
  for (int k = 0; k < su.rc.reacquire_after + 3; ++k) {
    // Each shot under its own random offset: no common bias fits them all.
    CHECK_FALSE(r.add(refused(rng.uniform(-5.0, 5.0), rng.uniform(-0.15, 0.15)), 0.0, 0.0, su.resolvers, bias));
    CHECK(r.streak() == std::min(k + 1, su.rc.reacquire_after - 1));
  }
  CHECK_FALSE(r.reacquiring());
}
