// The channel combiner: the one pick rule (and its agreement with the
// paper's |S| < N sqrt(2)/2 for a quadrature pair), switch and weighted
// combining against the resolvers' own answers, and the readout checks.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>

#include "qfusion/core/channel_combiner.hpp"

using namespace qfusion::core;
namespace hal = qfusion::hal;
using hal::ShotDecision;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

EngineConfig pair_config(DualCombine dual) {
  EngineConfig c;
  c.atom.channels = 2;
  c.atom.phi0_rad[0] = 0.0;
  c.atom.phi0_rad[1] = dm::kHalfPi;
  c.dual = dual;
  return c;
}

struct Pair {
  EngineConfig cfg;
  AtomModel models[kMaxChannels];
  FringeResolver resolvers[kMaxChannels];
  explicit Pair(const EngineConfig& c) : cfg(c) {
    for (int ch = 0; ch < 2; ++ch) {
      models[ch] = AtomModel(c.atom.wavelength_m, c.atom.half_interrogation_s, c.atom.phi0_rad[ch], 1.0, 0.0);
      resolvers[ch] = FringeResolver(models[ch], c.mode, c.quantum, c.resolver, c.atom.atoms_nominal);
    }
  }
  // Noise-free readouts of acceleration a on both channels.
  void readouts(double a, hal::ShotReadout* r) const {
    for (int ch = 0; ch < 2; ++ch) {
      r[ch] = hal::ShotReadout{};
      r[ch].channel = static_cast<std::uint8_t>(ch);
      r[ch].signal = models[ch].signal(a);
    }
  }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("pick rule: smallest distance from the linear part, ties to the lower channel, NaN never preferred", "[combiner]") {
  const AtomModel m[2] = {AtomModel(780e-9, 1e-3, 0.0, 1.0, 0.0), AtomModel(780e-9, 1e-3, 0.0, 1.0, 0.0)};
  const double s1[2] = {0.6, -0.2};
  CHECK(channel_nearest_linear_part(m, s1, 2, 0x3) == 1);
  CHECK(channel_nearest_linear_part(m, s1, 2, 0x1) == 0);  // only channel 0 is in
  CHECK(channel_nearest_linear_part(m, s1, 1, 0x3) == 0);  // one configured channel
  CHECK(channel_nearest_linear_part(m, s1, 2, 0x0) == -1);
  const double tie[2] = {-0.3, 0.3};
  CHECK(channel_nearest_linear_part(m, tie, 2, 0x3) == 0);
  const double nan_first[2] = {kNaN, 0.99};
  const double nan_second[2] = {0.99, kNaN};
  CHECK(channel_nearest_linear_part(m, nan_first, 2, 0x3) == 1);
  CHECK(channel_nearest_linear_part(m, nan_second, 2, 0x3) == 0);
  CHECK(distance_from_linear_part(m[0], kNaN) == 2.0);
  CHECK(distance_from_linear_part(m[0], 7.0) == 1.0);  // clipped, still a reading
  // Offset and contrast: the distance is on the normalised fringe coordinate.
  const AtomModel shifted(780e-9, 1e-3, 0.0, 0.5, 0.2);
  CHECK(distance_from_linear_part(shifted, 0.1) == Approx(0.2).margin(1e-15));
}

TEST_CASE("pick rule equals the paper's |S| < N sqrt(2)/2 for a quadrature pair", "[combiner]") {
  const Pair p(pair_config(DualCombine::Switch));
  int checked = 0;
  for (int k = 0; k < 2000; ++k) {
    const double a = 0.5 * p.models[0].fringe_period() * (k / 1000.0) + 1e-7;
    const double s[2] = {p.models[0].signal(a), p.models[1].signal(a)};
    const bool below0 = std::fabs(s[0]) < std::sqrt(2.0) / 2.0;
    const bool below1 = std::fabs(s[1]) < std::sqrt(2.0) / 2.0;
    REQUIRE_FALSE((below0 && below1));  // at most one of a pair is below the threshold
    if (!below0 && !below1) continue;   // both at the threshold (round-off)
    ++checked;
    INFO("a = " << a << " S = " << s[0] << ", " << s[1]);
    REQUIRE(channel_nearest_linear_part(p.models, s, 2, 0x3) == (below0 ? 0 : 1));
  }
  CHECK(checked > 1990);
}

TEST_CASE("switch combining resolves only the picked channel, as its resolver would", "[combiner]") {
  const Pair p(pair_config(DualCombine::Switch));
  for (double a : {0.3, 1.23, -4.56, 9.87}) {
    hal::ShotReadout r[2];
    p.readouts(a, r);
    const ShotPrior prior{a + 1e-4, 1e-6};
    const CombinedShot c = combine_channels(p.cfg, p.resolvers, r, 0x3, prior);
    const double s[2] = {r[0].signal, r[1].signal};
    const int pick = channel_nearest_linear_part(p.models, s, 2, 0x3);
    INFO("a = " << a << " pick " << pick);
    CHECK(c.used_mask == (1u << pick));
    const Resolution direct = p.resolvers[pick].resolve(r[pick].signal, 0.0, prior.a_prior, prior.var_prior);
    CHECK(c.res.decision == direct.decision);
    CHECK(same_bits(c.res.a_q, direct.a_q));
    CHECK(c.res.n == direct.n);
  }
  hal::ShotReadout r[2];
  p.readouts(0.3, r);
  CHECK(combine_channels(p.cfg, p.resolvers, r, 0x0, ShotPrior{0.3, 1e-6}).res.decision ==
        ShotDecision::MissingReadout);
}

TEST_CASE("weighted combining fuses by inverse variance and refuses an inconsistent pair", "[combiner]") {
  EngineConfig cfg = pair_config(DualCombine::Weighted);
  cfg.quantum.model = QuantumNoise::Detection;  // variances differ with the fringe position
  const Pair p(cfg);
  const double a = 0.37;
  hal::ShotReadout r[2];
  p.readouts(a, r);
  const ShotPrior prior{a, 1e-6};
  const Resolution r0 = p.resolvers[0].resolve(r[0].signal, 0.0, a, 1e-6);
  const Resolution r1 = p.resolvers[1].resolve(r[1].signal, 0.0, a, 1e-6);
  REQUIRE(r0.decision == ShotDecision::Accepted);
  REQUIRE(r1.decision == ShotDecision::Accepted);
  REQUIRE(r0.var_q != r1.var_q);

  const CombinedShot both = combine_channels(cfg, p.resolvers, r, 0x3, prior);
  CHECK(both.res.decision == ShotDecision::Accepted);
  CHECK(both.used_mask == 3u);
  const double w0 = 1.0 / r0.var_q, w1 = 1.0 / r1.var_q;
  CHECK(both.res.var_q == Approx(1.0 / (w0 + w1)).epsilon(1e-14));
  CHECK(both.res.a_q == Approx((w0 * r0.a_q + w1 * r1.a_q) / (w0 + w1)).epsilon(1e-14));
  CHECK(both.res.var_q < std::fmin(r0.var_q, r1.var_q));
  CHECK(both.res.n == (r0.var_q <= r1.var_q ? r0.n : r1.n));  // (s, n) of the sharper one

  SECTION("one channel refused: the other one's resolution") {
    r[0].signal = kNaN;
    const CombinedShot one = combine_channels(cfg, p.resolvers, r, 0x3, prior);
    CHECK(one.used_mask == 2u);
    CHECK(same_bits(one.res.a_q, r1.a_q));
  }
  SECTION("both refused: the first channel's refusal") {
    r[0].signal = kNaN;
    r[1].signal = 1.7;
    const CombinedShot none = combine_channels(cfg, p.resolvers, r, 0x3, prior);
    CHECK(none.used_mask == 0u);
    CHECK(none.res.decision == ShotDecision::RejectedBadReadout);
  }
  SECTION("a pair more than residual_sigma apart is inconsistent") {
    // Both channels mid-fringe (phase pi/4 + 4 pi on channel 0), channel 1
    // read 0.01 m/s^2 off: each alone fits a prior of sigma 0.01, but the
    // two differ by ~9 sigma of their own noise.
    const double a_mid = (dm::kPi / 4.0 + 2.0 * dm::kTwoPi) / p.models[0].scale();
    const ShotPrior wide{a_mid, 1e-4};
    hal::ShotReadout far[2];
    p.readouts(a_mid, far);
    far[1].signal = p.models[1].signal(a_mid + 0.01);
    for (int ch = 0; ch < 2; ++ch) {
      REQUIRE(p.resolvers[ch].resolve(far[ch].signal, 0.0, wide.a_prior, wide.var_prior).decision ==
              ShotDecision::Accepted);
    }
    const CombinedShot bad = combine_channels(cfg, p.resolvers, far, 0x3, wide);
    CHECK(bad.res.decision == ShotDecision::RejectedInconsistent);
    CHECK(bad.used_mask == 0u);
  }
}

TEST_CASE("readout checks refuse what the fringe model cannot produce", "[combiner]") {
  const EngineConfig cfg;
  const AtomModel m(780e-9, 1e-3, 0.0, 1.0, 0.0);
  const FringeResolver res(m, cfg.mode, cfg.quantum, cfg.resolver, cfg.atom.atoms_nominal);
  const ShotPrior prior{0.01, 1e-6};
  hal::ShotReadout ok;
  ok.signal = m.signal(0.01);
  REQUIRE(resolve_readout(cfg, res, ok, prior).decision == ShotDecision::Accepted);
  auto refused = [&](double signal, double atoms) {
    hal::ShotReadout r = ok;
    r.signal = signal;
    r.atoms = atoms;
    return resolve_readout(cfg, res, r, prior).decision == ShotDecision::RejectedBadReadout;
  };
  CHECK(refused(kNaN, 0.0));
  CHECK(refused(ok.signal, kNaN));
  CHECK(refused(ok.signal, 0.5));    // fractional atom number
  CHECK(refused(ok.signal, -3.0));
  CHECK(refused(1.6, 0.0));          // |S/N| > 1.5
  CHECK(refused(1.0 + 5.0 / std::sqrt(cfg.atom.atoms_nominal) + 1e-3, 0.0));  // beyond the fringe by > 5 sigma_S
  CHECK_FALSE(refused(1.0 + 4.0 / std::sqrt(cfg.atom.atoms_nominal), 0.0));
  CHECK_FALSE(refused(ok.signal, 2e4));
}
