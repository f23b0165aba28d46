// Engine on synthetic HAL events: classical sample faults (held, dropped,
// saturated), shots whose window touches them, sequence and time gaps.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <vector>

#include "engine_helpers.hpp"
#include "engine_run.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;

TEST_CASE("engine holds non-finite and out-of-range classical samples and drops backwards time", "[engine]") {
  const GenConfig g = clean_gen(6.0, 107);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev = gen.events;
  // Samples far from any shot window (shots at 0.5015 s + k): 1.25 s, 1.75 s, 2.25 s, 2.75 s
  const hal::TimeNs t_nan = g.t_start_ns + 1'250'000'000, t_inf = g.t_start_ns + 1'750'000'000;
  const hal::TimeNs t_rng = g.t_start_ns + 2'250'000'000, t_back = g.t_start_ns + 2'750'000'000;
  const hal::TimeNs t_sat = g.t_start_ns + 3'250'000'000;
  ev[find_classical(ev, t_nan)].classical.accel = kNaN;
  ev[find_classical(ev, t_inf)].classical.accel = -kInf;
  ev[find_classical(ev, t_rng)].classical.accel = 2500.0;  // range 2000
  ev[find_classical(ev, t_back)].classical.t = t_back - 12'000'000;
  ev[find_classical(ev, t_sat)].classical.status = hal::classical_status::kSaturated;
  Run run{EngineConfig{}};
  run.feed(ev);
  run.eng.flush();
  const EngineCounters& c = run.eng.counters();
  CHECK(c.classical_received == gen.sample_t.size());
  CHECK(c.classical_held_nonfinite == 2);
  CHECK(c.classical_held_range == 1);
  CHECK(c.classical_dropped_time == 1);
  CHECK(c.classical_saturated == 1);
  check_sums(c);
  // one output per sample not dropped, none for the backwards one
  REQUIRE(run.sink.fused.size() == gen.sample_t.size() - 1);
  std::map<hal::TimeNs, std::size_t> at;
  for (std::size_t i = 0; i < run.sink.fused.size(); ++i) at[run.sink.fused[i].t] = i;
  CHECK(at.count(t_back) == 0);
  CHECK(at.count(t_back - 12'000'000) == 0);
  for (hal::TimeNs t : {t_nan, t_inf, t_rng}) {
    REQUIRE(at.count(t) == 1);
    const std::size_t i = at[t];
    const hal::FusedOutput& o = run.sink.fused[i];
    INFO("held sample at " << t);
    CHECK((o.flags & hal::fused_flags::kHeld) != 0);
    CHECK(all_finite(o));
    // previous value held: the same classical reading a_c = a_out (1 + s) + b
    // as the previous output (the output blend moves b a little every sample)
    const hal::FusedOutput& p = run.sink.fused[i - 1];
    CHECK(o.accel * (1.0 + o.scale_factor) + o.bias ==
          Approx(p.accel * (1.0 + p.scale_factor) + p.bias).epsilon(1e-13).margin(1e-13));
  }
  REQUIRE(at.count(t_sat) == 1);
  CHECK((run.sink.fused[at[t_sat]].flags & hal::fused_flags::kClassicalSaturated) != 0);
  CHECK((run.sink.fused[at[t_sat]].flags & hal::fused_flags::kHeld) == 0);
  std::size_t held = 0;
  for (const hal::FusedOutput& o : run.sink.fused) {
    REQUIRE(all_finite(o));
    held += (o.flags & hal::fused_flags::kHeld) ? 1 : 0;
  }
  CHECK(held == 3);
  // velocity / position continue smoothly: no jump at the held samples
  for (std::size_t i = 1; i < run.sink.fused.size(); ++i)
    REQUIRE(std::fabs(run.sink.fused[i].velocity - run.sink.fused[i - 1].velocity) < 1.0);
  // shots unaffected
  CHECK(c.shot_count(ShotDecision::Accepted) == gen.shots.size());
}

TEST_CASE("engine refuses a shot whose window touches a held or saturated sample", "[engine]") {
  const GenConfig g = clean_gen(8.0, 108);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev = gen.events;
  const hal::TimeNs dt = 5'000'000;
  auto window_sample = [&](const ShotTruth& st) {
    return g.t_start_ns + sample_index(g, st.t) * dt;  // left bracket of the window
  };
  ev[find_classical(ev, window_sample(gen.shots[2]))].classical.accel = kNaN;
  ev[find_classical(ev, window_sample(gen.shots[4]) + dt)].classical.accel = 9999.0;
  ev[find_classical(ev, window_sample(gen.shots[5]))].classical.status = hal::classical_status::kSaturated;
  Run run{EngineConfig{}};
  run.feed(ev);
  run.eng.flush();
  for (int k : {2, 4, 5}) {
    const hal::ShotStatus* s = run.shot(gen.shots[static_cast<std::size_t>(k)].seq);
    REQUIRE(s != nullptr);
    INFO("shot " << k);
    CHECK(s->decision == ShotDecision::RejectedNoClassical);
  }
  for (int k : {1, 3, 6}) {
    const hal::ShotStatus* s = run.shot(gen.shots[static_cast<std::size_t>(k)].seq);
    REQUIRE(s != nullptr);
    CHECK(s->decision == ShotDecision::Accepted);
  }
  CHECK(run.eng.counters().shot_count(ShotDecision::RejectedNoClassical) == 3);
}

TEST_CASE("engine flags classical sequence and time gaps", "[engine]") {
  const GenConfig g = clean_gen(4.0, 109);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev = gen.events;
  // sample counter skip at 1.25 s: every later sample's seq + 1
  const std::size_t i0 = find_classical(ev, g.t_start_ns + 1'250'000'000);
  for (std::size_t i = i0; i < ev.size(); ++i)
    if (ev[i].kind == hal::InputEvent::Kind::Classical) ++ev[i].classical.seq;
  // a 200 ms hole at 2.2 s .. 2.4 s (max_gap 0.1 s)
  std::vector<hal::InputEvent> kept;
  for (const hal::InputEvent& e : ev) {
    if (e.kind == hal::InputEvent::Kind::Classical && e.classical.t > g.t_start_ns + 2'200'000'000 &&
        e.classical.t < g.t_start_ns + 2'400'000'000)
      continue;
    kept.push_back(e);
  }
  Run run{EngineConfig{}};
  run.feed(kept);
  run.eng.flush();
  const EngineCounters& c = run.eng.counters();
  CHECK(c.classical_seq_gaps >= 1);
  CHECK(c.classical_time_gaps == 1);
  std::size_t gap_flags = 0;
  for (const hal::FusedOutput& o : run.sink.fused) {
    if (o.flags & hal::fused_flags::kClassicalGap) {
      ++gap_flags;
      CHECK((o.t == g.t_start_ns + 1'250'000'000 || o.t == g.t_start_ns + 2'400'000'000));
    }
  }
  CHECK(gap_flags >= 2);
  check_sums(c);
}
