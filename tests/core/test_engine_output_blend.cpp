// The output blend (filter.output_bias_tau_s, engine_output.cpp): off, the
// output applies the filter's bias as before; on, the output's bias follows
// the filter's with the configured time constant, the navigation does not
// see it, and the output sigma carries the lag.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "engine_helpers.hpp"
#include "engine_run.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

namespace {

EngineConfig with_tau(double tau_s) {
  EngineConfig c = known_model_config();
  c.filter.output_bias_tau_s = tau_s;
  // The blend waits for a converged filter (engine_output.cpp); these runs
  // are seconds long: count the filter converged from its first shot.
  c.filter.converged_sigma = 1.0;
  return c;
}

// The fused output sample with this time.
const hal::FusedOutput& at(const Run& r, hal::TimeNs t) {
  for (const hal::FusedOutput& o : r.sink.fused)
    if (o.t == t) return o;
  FAIL("no fused output at t = " << t);
  return r.sink.fused.front();
}

}  // namespace

TEST_CASE("output blend off applies the filter's bias bit for bit", "[engine][output_blend]") {
  // Off (0): a_out = (a_c - b) * (1 / (1 + s)) with b a bias the filter
  // published (0 before the first shot): the arithmetic the engine had
  // before the key, bit for bit, so its outputs are unchanged.
  const Generated g = generate(clean_gen(30.0, 11));
  Run off(with_tau(0.0));
  off.feed(g.events);
  REQUIRE(off.sink.shots.size() >= 25);
  std::size_t e = 0;
  std::size_t moved = 0;
  double last_bias = 0.0;
  for (const hal::FusedOutput& o : off.sink.fused) {
    while (e < g.events.size() &&
           !(g.events[e].kind == hal::InputEvent::Kind::Classical && g.events[e].classical.t == o.t))
      ++e;
    REQUIRE(e < g.events.size());
    const double a_c = g.events[e].classical.accel;
    CHECK(o.accel == (a_c - o.bias) * (1.0 / (1.0 + o.scale_factor)));
    bool published = o.bias == 0.0;
    for (const hal::ShotStatus& s : off.sink.shots) published = published || s.bias == o.bias;
    CHECK(published);
    if (o.bias != last_bias) ++moved;
    last_bias = o.bias;
  }
  // The output stepped at (nearly) every shot: the steps the blend removes.
  CHECK(moved + 2 >= off.sink.shots.size());
}

TEST_CASE("output blend moves the output bias by 1 - exp(-dt/tau) of its gap, navigation unchanged",
          "[engine][output_blend]") {
  const double tau = 5.0;
  const Generated g = generate(clean_gen(40.0, 12));
  // No shots after 20 s: the filter's bias then stays put and the output's
  // gap to it must decay as exp(-t/tau) from the last correction.
  const hal::TimeNs t_stop = 20 * kNsPerS;
  std::vector<hal::InputEvent> ev;
  for (const hal::InputEvent& e : g.events) {
    const bool shot = e.kind != hal::InputEvent::Kind::Classical;
    if (!shot || event_time(e) < t_stop) ev.push_back(e);
  }
  Run off(with_tau(0.0));
  Run on(with_tau(tau));
  off.feed(ev);
  on.feed(ev);
  REQUIRE(on.sink.fused.size() == off.sink.fused.size());
  REQUIRE(on.sink.shots.size() >= 15);
  REQUIRE(on.sink.shots.back().decision == hal::ShotDecision::Accepted);

  bool snapped = false;
  double worst_rel = 0.0;
  double max_jump = 0.0;
  for (std::size_t i = 0; i < on.sink.fused.size(); ++i) {
    const hal::FusedOutput& a = on.sink.fused[i];
    const hal::FusedOutput& b = off.sink.fused[i];
    REQUIRE(a.t == b.t);
    // The navigation integrates the filter's bias in both: bit for bit.
    CHECK(a.velocity == b.velocity);
    CHECK(a.position == b.position);
    // sigma^2 grows by the known lag d^2 / (1 + s)^2.
    const double d = b.bias - a.bias;
    const double g2 = (1.0 + a.scale_factor) * (1.0 + a.scale_factor);
    CHECK(a.accel_sigma * a.accel_sigma - b.accel_sigma * b.accel_sigma ==
          Approx(d * d / g2).margin(1e-18));
    if (i == 0) continue;
    const hal::FusedOutput& p = on.sink.fused[i - 1];
    // Before the first accepted shot and at it, the output has the filter's bias.
    if (!snapped && b.bias != 0.0) {
      CHECK(a.bias == b.bias);
      snapped = true;
      continue;
    }
    if (!snapped) {
      CHECK(a.bias == b.bias);
      continue;
    }
    // One step of the blend: gap_new = gap_old * e^{-dt/tau} towards the
    // filter's current bias.
    const double dt = static_cast<double>(a.t - p.t) * 1e-9;
    const double want = b.bias + (p.bias - b.bias) * std::exp(-dt / tau);
    const double rel = std::fabs(a.bias - want) / (std::fabs(p.bias - b.bias) + 1e-300);
    if (rel > worst_rel) worst_rel = rel;
    // The output never steps by more than the blend's share of a correction.
    const double jump = std::fabs(a.bias - p.bias) / (std::fabs(b.bias - p.bias) + 1e-300);
    if (jump > max_jump) max_jump = jump;
  }
  CHECK(snapped);
  CHECK(worst_rel < 1e-9);
  CHECK(max_jump <= 1.0 - std::exp(-0.0051 / tau));

  // tau seconds after the last correction the gap is e^{-1} of what it was.
  const hal::TimeNs t_last = on.sink.shots.back().t_trigger;
  const hal::TimeNs t0 = (t_last / kNsPerS + 1) * kNsPerS;  // a sample time after the readout
  const double gap0 = at(off, t0).bias - at(on, t0).bias;
  const double gap1 = at(off, t0 + to_ns(tau)).bias - at(on, t0 + to_ns(tau)).bias;
  REQUIRE(std::fabs(gap0) > 1e-7);
  CHECK(gap1 / gap0 == Approx(std::exp(-1.0)).epsilon(1e-9));
}

TEST_CASE("output blend: until the filter has converged the output applies the filter's bias", "[engine][output_blend]") {
  // 40 shots leave the bias sigma near 2e-4, above the default
  // converged_sigma (1e-4): a start-up correction is information and is
  // applied at once, not over tau.
  const Generated g = generate(clean_gen(40.0, 12));
  EngineConfig cfg = known_model_config();
  cfg.filter.output_bias_tau_s = 100.0;
  Run on(cfg);
  cfg.filter.output_bias_tau_s = 0.0;
  Run off(cfg);
  on.feed(g.events);
  off.feed(g.events);
  REQUIRE(on.sink.fused.size() == off.sink.fused.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < on.sink.fused.size(); ++i) {
    REQUIRE(!(on.sink.fused[i].flags & hal::fused_flags::kBiasConverged));
    if (on.sink.fused[i].bias != off.sink.fused[i].bias) ++differ;
  }
  CHECK(differ == 0);
}
