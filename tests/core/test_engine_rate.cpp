// The engine at 4 kHz classical input: the ring's reach for a late readout
// (and its counted refusal beyond), the group delay, determinism.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "bit_equal.hpp"
#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;
using hal::TimeNs;

namespace {

constexpr double kRate = 4000.0;

EngineConfig config_4k(bool paper = false) {
  EngineConfig c = paper ? paper_config() : known_model_config();
  c.classical.rate_hz = kRate;
  return c;
}

// Noise-free 4 kHz samples of a 50 Hz 5 m/s^2 tone on the mid-fringe level.
GenConfig tone_gen(double duration_s) {
  GenConfig g = clean_gen(duration_s, 77);
  g.classical_rate_hz = kRate;
  g.amp = 5.0;
  g.freq_hz = 50.0;
  g.classical_sigma = 0.0;
  g.bias_const = 0.0;
  g.gm_sigma = 0.0;
  g.quantum_accel_sigma = 0.0;
  return g;
}

// The same stream as a sensor with group delay d would give it: the sample
// stamped t_k reads a(t_k - d).
std::vector<hal::InputEvent> delayed(const GenConfig& g, std::vector<hal::InputEvent> ev, TimeNs d) {
  for (hal::InputEvent& e : ev) {
    if (e.kind == hal::InputEvent::Kind::Classical) e.classical.accel = truth_accel(g, e.classical.t - d);
  }
  return ev;
}

struct Run {
  RecordingSink sink;
  EngineCounters counters;
};

void run(const EngineConfig& cfg, const std::vector<hal::InputEvent>& ev, Run& r) {
  Engine e(cfg, r.sink);
  REQUIRE(e.configured());
  for (const hal::InputEvent& x : ev) e.on_event(x);
  e.flush();
  r.counters = e.counters();
}

}  // namespace

TEST_CASE("at 4 kHz the ring holds a shot's window for a readout 0.99 s late and refuses it, counted, at 1.04 s", "[engine][rate]") {
  // The ring holds 4096 samples, 4095 h = 1.02375 s of stamps; a shot is
  // resolved when its readout arrives (t_rx = t0 + latency) and the cubic
  // window needs the sample before the one at or before t0: it is there
  // for latencies up to 4095 h - 2 h = 1.0233 s.
  CHECK(ClassicalRing::kCapacity == 4096);
  for (double latency : {0.99, 1.04}) for (bool paper : {false, true}) {
    DYNAMIC_SECTION("latency " << latency << (paper ? " paper" : " qfusion")) {
      GenConfig g = clean_gen(20.0, 5);
      g.classical_rate_hz = kRate;
      g.readout_latency_s = latency - 2e-3;  // t_rx = t0 + 2T + this
      const Generated gen = generate(g);
      EngineConfig cfg = config_4k(paper);
      cfg.timing.max_readout_latency_s = 2.0;
      cfg.timing.readout_timeout_s = 2.0;
      REQUIRE(validate(cfg).ok);
      Run r;
      run(cfg, gen.events, r);
      const std::uint64_t shots = r.counters.shots_total();
      REQUIRE(shots >= 18);
      const std::uint64_t no_classical = r.counters.shot_count(ShotDecision::RejectedNoClassical);
      if (latency < 1.0) {
        CHECK(r.counters.shots_window_evicted == 0);
        CHECK(no_classical == 0);
        if (!paper) CHECK(r.counters.shot_count(ShotDecision::Accepted) >= shots - 1);
      } else {
        // Every shot: refused, each counted once (paper mode too: the oldest
        // sample left is not the one nearest the shot).
        CHECK(r.counters.shots_window_evicted == shots);
        CHECK(no_classical == shots);
      }
    }
  }
}

TEST_CASE("a delayed 4 kHz stream with its group_delay_s gives the undelayed stream's prior", "[engine][rate][delay]") {
  const GenConfig g = tone_gen(8.0);
  const Generated gen = generate(g);
  const TimeNs h = 250'000;
  SECTION("a delay of whole sample periods: bit-identical priors in both modes") {
    // The delayed stream's samples are the undelayed ones shifted by 4
    // indices, so the window sees the same values at the same relative times.
    for (bool paper : {false, true}) {
      EngineConfig c0 = config_4k(paper);
      EngineConfig cd = c0;
      cd.classical.group_delay_s = 4e-3 / 4.0;  // 4 h = 1 ms
      Run a, b;
      run(c0, gen.events, a);
      run(cd, delayed(g, gen.events, 4 * h), b);
      REQUIRE(a.sink.shots.size() >= 6);
      REQUIRE(a.sink.shots.size() == b.sink.shots.size());
      for (std::size_t i = 0; i < a.sink.shots.size(); ++i) {
        INFO((paper ? "paper" : "qfusion") << " shot " << i);
        CHECK(b.sink.shots[i].a_prior == a.sink.shots[i].a_prior);
        CHECK(b.sink.shots[i].decision == a.sink.shots[i].decision);
      }
    }
  }
  SECTION("any delay: the first prior within twice the cubic bound") {
    // Both predict the same window integral from differently phased samples,
    // each within 9/384 A w^4 h^4 = 4.5e-6 of it (test_window_rate.cpp); the
    // first shot's prior has no bias estimate in it yet. Ignoring the delay
    // would be off by up to A w d = 0.58 m/s^2.
    const double w = 2.0 * kPi * 50.0, hs = 0.25e-3;
    const double bound = 9.0 / 384.0 * 5.0 * w * w * w * w * hs * hs * hs * hs;
    for (double d : {3.7e-4, 2.1e-3, 0.0999}) {
      EngineConfig c0 = config_4k();
      EngineConfig cd = c0;
      cd.classical.group_delay_s = d;
      Run a, b;
      run(c0, gen.events, a);
      run(cd, delayed(g, gen.events, static_cast<TimeNs>(std::llround(d * 1e9))), b);
      REQUIRE(!a.sink.shots.empty());
      REQUIRE(b.sink.shots.size() == a.sink.shots.size());
      INFO("delay " << d);
      REQUIRE(a.sink.shots[0].decision != ShotDecision::RejectedNoClassical);
      CHECK(std::fabs(b.sink.shots[0].a_prior - a.sink.shots[0].a_prior) <= 2.0 * bound);
    }
  }
}

TEST_CASE("two engines fed the same faulty 4 kHz stream give bit-identical outputs", "[determinism][rate]") {
  GenConfig g = clean_gen(40.0, 211);
  g.classical_rate_hz = kRate;
  g.amp = 0.3;
  g.faults.classical_nonfinite = 0.0005;
  g.faults.classical_saturated = 0.0005;
  g.faults.classical_seq_skip = 0.0005;
  g.faults.readout_late = 0.05;
  g.faults.readout_missing = 0.05;
  const Generated gen = generate(g);
  const EngineConfig cfg = config_4k();
  HashingSink a, b, c;
  Engine ea(cfg, a), eb(cfg, b);
  for (const hal::InputEvent& e : gen.events) ea.on_event(e);
  for (const hal::InputEvent& e : gen.events) eb.on_event(e);
  ea.flush();
  eb.flush();
  REQUIRE(a.fused_count > 150000);
  REQUIRE(a.shot_count > 30);
  CHECK(a.fused_hash.digest() == b.fused_hash.digest());
  CHECK(a.shot_hash.digest() == b.shot_hash.digest());
  // the digests can differ: another seed
  GenConfig g2 = g;
  g2.seed = 212;
  Engine ec(cfg, c);
  for (const hal::InputEvent& e : generate(g2).events) ec.on_event(e);
  ec.flush();
  CHECK(a.shot_hash.digest() != c.shot_hash.digest());
}
