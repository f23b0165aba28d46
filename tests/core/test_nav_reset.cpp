// The navigation's sigma (NavSigma) against hand-derived closed forms, and
// the navigation origin reset (Engine::request_nav_reset): applied at the
// next classical sample, position and its sigma to 0, velocity untouched,
// deterministic.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <vector>

#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/core/nav_sigma.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

namespace {

struct NavRecord final : hal::OutputSink {
  std::vector<hal::FusedOutput> fused;
  std::vector<double> sv, sp;
  const Engine* e = nullptr;
  void on_fused(const hal::FusedOutput& o) override {
    fused.push_back(o);
    sv.push_back(e->nav_sigma().velocity_sigma());
    sp.push_back(e->nav_sigma().position_sigma());
  }
  void on_shot(const hal::ShotStatus&) override {}
};

// Runs the events; before the classical sample with seq reset_seq (if >= 0)
// the origin reset is requested.
void run(const Generated& g, std::int64_t reset_seq, NavRecord& rec) {
  Engine e(known_model_config(), rec);
  e.track_nav_sigma(true);  // as a navigation output asks for it
  rec.e = &e;
  for (const hal::InputEvent& ev : g.events) {
    if (ev.kind == hal::InputEvent::Kind::Classical && static_cast<std::int64_t>(ev.classical.seq) == reset_seq)
      e.request_nav_reset();
    e.on_event(ev);
  }
  rec.e = nullptr;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("NavSigma: white and correlated parts against their closed forms") {
  // White acceleration noise q per sample, N steps of dt: Pvv = N q dt^2 and
  // Ppp = q dt^4 sum_{m<N} (m + 1/2)^2 = q dt^4 (N^3/3 - N/12) (the m-th
  // last kick moves p by dt^2 (m + 1/2)).
  const double dt = 0.005, q = 4e-6;
  const int N = 2000;
  const double Nd = N;
  NavSigma w;
  for (int i = 0; i < N; ++i) w.step(dt, 0.0, q);
  CHECK(w.velocity_sigma() == Approx(std::sqrt(Nd * q) * dt).epsilon(1e-12));
  CHECK(w.position_sigma() == Approx(std::sqrt(q * std::pow(dt, 4) * (Nd * Nd * Nd / 3.0 - Nd / 12.0))).epsilon(1e-9));
  // A constant correlated error sa: exactly sa T and sa T^2 / 2 (T = N dt).
  NavSigma c;
  const double sa = 3e-4;
  for (int i = 0; i < N; ++i) c.step(dt, sa, 0.0);
  const double T = Nd * dt;
  CHECK(c.velocity_sigma() == Approx(sa * T).epsilon(1e-12));
  CHECK(c.position_sigma() == Approx(0.5 * sa * T * T).epsilon(1e-12));
  // A reset keeps the velocity terms; the position grows again from 0.
  const double v_before = c.velocity_sigma();
  c.reset_position();
  CHECK(c.position_sigma() == 0.0);
  CHECK(c.velocity_sigma() == v_before);
  c.step(dt, sa, 0.0);
  CHECK(c.position_sigma() == Approx(v_before * dt + 0.5 * sa * dt * dt).epsilon(1e-12));
  // Unknown stays unknown (NaN) through steps.
  c.set_unknown();
  c.step(dt, sa, q);
  CHECK(std::isnan(c.velocity_sigma()));
}

TEST_CASE("Engine navigation reset: position and its sigma to 0 at the next sample, velocity untouched") {
  const Generated g = generate(clean_gen(40.0, 5));
  NavRecord ref, rst, rst2;
  run(g, -1, ref);
  const std::int64_t k = 4000;  // 20 s at 200 Hz
  run(g, k, rst);
  run(g, k, rst2);
  REQUIRE(ref.fused.size() == rst.fused.size());
  REQUIRE(ref.fused.size() > static_cast<std::size_t>(k) + 100);
  std::size_t at = 0;
  for (std::size_t i = 0; i < rst.fused.size(); ++i) {
    if (rst.fused[i].seq == static_cast<std::uint32_t>(k)) at = i;
  }
  REQUIRE(at > 0);
  CHECK(ref.fused[at].position != 0.0);
  CHECK(rst.fused[at].position == 0.0);
  CHECK(rst.sp[at] == 0.0);
  CHECK(ref.sp[at] > 0.0);
  for (std::size_t i = 0; i < rst.fused.size(); ++i) {
    INFO("output " << i);
    // Velocity, its sigma and every other output: the same bits.
    REQUIRE(same_bits(rst.fused[i].velocity, ref.fused[i].velocity));
    REQUIRE(same_bits(rst.sv[i], ref.sv[i]));
    REQUIRE(same_bits(rst.fused[i].accel, ref.fused[i].accel));
    if (i < at) {
      REQUIRE(same_bits(rst.fused[i].position, ref.fused[i].position));
    } else {
      // The same increments from 0: p_ref - p_ref(at), to rounding.
      REQUIRE(rst.fused[i].position == Approx(ref.fused[i].position - ref.fused[at].position).margin(1e-9));
    }
    // Deterministic: a second run with the same reset, the same bits.
    REQUIRE(same_bits(rst2.fused[i].position, rst.fused[i].position));
    REQUIRE(same_bits(rst2.sp[i], rst.sp[i]));
  }
}

TEST_CASE("Engine navigation sigma bounds the velocity and position error") {
  // The sigma is a bound (nav_sigma.hpp): the correlated part's std adds up
  // linearly. The error starts as the whole initial bias error (the engine
  // starts from b = 0, the truth has 2e-3 + GM, inside const_bias_sigma0).
  // Fixed seeds; |error| <= 3 sigma at every sample is expected with room
  // for a consistent filter (the bound is conservative), and fails if the
  // sigma were the white part alone (that part is ~100x smaller).
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Generated g = generate(clean_gen(60.0, seed));
    NavRecord r;
    run(g, -1, r);
    // The truth integrated with the same trapezoid rule from the first sample.
    double v = 0, p = 0, worst_v = 0, worst_p = 0;
    // A clean stream: output i is nominal sample i (seqs consecutive from the generator's first).
    for (std::size_t i = 1; i < r.fused.size() && i < g.sample_truth.size(); ++i) {
      REQUIRE(r.fused[i].seq == r.fused[0].seq + i);
      REQUIRE(r.fused[i].t == g.sample_t[i]);
      const double dt = static_cast<double>(g.sample_t[i] - g.sample_t[i - 1]) * 1e-9;
      const double v_new = v + 0.5 * (g.sample_truth[i - 1] + g.sample_truth[i]) * dt;
      p += 0.5 * (v + v_new) * dt;
      v = v_new;
      worst_v = std::max(worst_v, std::fabs(r.fused[i].velocity - v) / r.sv[i]);
      worst_p = std::max(worst_p, std::fabs(r.fused[i].position - p) / r.sp[i]);
    }
    INFO("seed " << seed << ": worst |err| / sigma: v " << worst_v << ", p " << worst_p);
    CHECK(worst_v <= 3.0);
    CHECK(worst_p <= 3.0);
  }
}
