// Engine on synthetic HAL events (tests/support/event_gen): pairing, every
// fault reaction and its counter, counter sums, one output per sample, bias
// convergence against a derived sigma, paper mode, unconfigured refusal, and
// the two-interferometer modes.
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;

namespace {

struct Run {
  RecordingSink sink;
  Engine eng;
  explicit Run(const EngineConfig& c) : eng(c, sink) {}
  void feed(const std::vector<hal::InputEvent>& evs) {
    for (const hal::InputEvent& e : evs) eng.on_event(e);
  }
  const hal::ShotStatus* shot(std::uint32_t seq) const {
    for (const hal::ShotStatus& s : sink.shots)
      if (s.seq == seq) return &s;
    return nullptr;
  }
  std::size_t shots_with_seq(std::uint32_t seq) const {
    std::size_t n = 0;
    for (const hal::ShotStatus& s : sink.shots) n += (s.seq == seq) ? 1 : 0;
    return n;
  }
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::size_t find_readout(const std::vector<hal::InputEvent>& ev, std::uint32_t seq, int ch = 0) {
  for (std::size_t i = 0; i < ev.size(); ++i)
    if (ev[i].kind == hal::InputEvent::Kind::Readout && ev[i].readout.seq == seq && ev[i].readout.channel == ch)
      return i;
  return ev.size();
}

std::size_t find_classical(const std::vector<hal::InputEvent>& ev, hal::TimeNs t) {
  for (std::size_t i = 0; i < ev.size(); ++i)
    if (ev[i].kind == hal::InputEvent::Kind::Classical && ev[i].classical.t == t) return i;
  return ev.size();
}

// Counter groups must add up exactly as counters.hpp says.
void check_sums(const EngineCounters& c) {
  CHECK(c.classical_received ==
        c.classical_accepted + c.classical_held_nonfinite + c.classical_held_range + c.classical_dropped_time);
  CHECK(c.triggers_received == c.triggers_accepted + c.trigger_glitches + c.triggers_dropped_time + c.triggers_overflow);
  CHECK(c.readouts_received == c.readouts_matched + c.readouts_no_trigger + c.readouts_duplicate +
                                   c.readouts_bad_channel + c.readouts_late);
}

}  // namespace

TEST_CASE("engine pairs triggers and readouts by seq and resolves the right fringe", "[engine]") {
  const GenConfig g = clean_gen(30.0, 101);
  const Generated gen = generate(g);
  Run run{EngineConfig{}};
  REQUIRE(run.eng.configured());
  run.feed(gen.events);
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == gen.shots.size());
  const double scale = gen_scale(g);
  for (std::size_t i = 0; i < gen.shots.size(); ++i) {
    const ShotTruth& st = gen.shots[i];
    const hal::ShotStatus& s = run.sink.shots[i];
    INFO("shot " << i << " seq " << st.seq);
    CHECK(s.seq == st.seq);
    CHECK(s.t_trigger == st.t);
    CHECK(s.decision == ShotDecision::Accepted);
    const RefDecomp d = ref_decompose(scale * st.a_shot[0] + g.phi0[0]);
    CHECK(static_cast<int>(s.branch) == d.branch);
    CHECK(s.fringe == d.n);
    // the noise-free inversion of the shot's own signal
    CHECK(std::fabs(s.a_quantum - st.a_shot[0]) <= 1e-9);
    CHECK(s.channel_mask == 1);
    CHECK(all_finite(s));
  }
  const EngineCounters& c = run.eng.counters();
  CHECK(c.readouts_matched == gen.shots.size());
  CHECK(c.triggers_accepted == gen.shots.size());
  CHECK(c.shot_count(ShotDecision::Accepted) == gen.shots.size());
  check_sums(c);
}

TEST_CASE("engine pairs by seq, not by arrival order, with two shots pending", "[engine]") {
  // Triggers A and B 0.3 s apart; B's readout arrives before A's. The truth
  // ramps at 0.2 m/s^2 per s, so A and B differ by 0.06 m/s^2 (~1 rad): a
  // swapped pairing would put a_quantum 100 sigma off.
  GenConfig g = clean_gen(6.0, 102);
  g.first_shot_s = 100.0;  // no generated shots
  g.ramp = 0.2;
  g.bias_const = 5e-4;
  g.gm_sigma = 0.0;
  const Generated gen = generate(g);
  const double scale = gen_scale(g);
  // A trigger time where both windows sit well away from the fringe peaks.
  hal::TimeNs tA = 0;
  for (int i = 0; i < 400 && tA == 0; ++i) {
    const hal::TimeNs t = g.t_start_ns + to_ns(2.0015) + i * 5'000'000;
    const double ca = std::cos(scale * truth_window(g, t)), cb = std::cos(scale * truth_window(g, t + 300'000'000));
    if (std::fabs(ca) > 0.7 && std::fabs(cb) > 0.7) tA = t;
  }
  REQUIRE(tA != 0);
  const hal::TimeNs tB = tA + 300'000'000;
  const double aA = truth_window(g, tA), aB = truth_window(g, tB);
  std::vector<hal::InputEvent> extra = {
      ev_trigger(tA, 500),
      ev_trigger(tB, 501),
      ev_readout(tA + 420'000'000, 501, 0, std::sin(scale * aB), 1e4),
      ev_readout(tA + 450'000'000, 500, 0, std::sin(scale * aA), 1e4),
  };
  EngineConfig cfg;
  cfg.filter.const_bias_sigma0 = 1e-3;  // a prior good enough for a cold start anywhere on the fringe
  Run run{cfg};
  run.feed(merged(gen.events, extra));
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == 2);
  const hal::ShotStatus* a = run.shot(500);
  const hal::ShotStatus* b = run.shot(501);
  REQUIRE(a != nullptr);
  REQUIRE(b != nullptr);
  CHECK(a->t_trigger == tA);
  CHECK(b->t_trigger == tB);
  CHECK(a->decision == ShotDecision::Accepted);
  CHECK(b->decision == ShotDecision::Accepted);
  CHECK(a->a_quantum == Approx(aA).margin(1e-9));
  CHECK(b->a_quantum == Approx(aB).margin(1e-9));
  CHECK(run.eng.counters().readouts_matched == 2);
}

TEST_CASE("engine counts readouts without trigger, duplicates, late and bad-channel readouts", "[engine]") {
  const GenConfig g = clean_gen(12.0, 103);
  const Generated gen = generate(g);
  REQUIRE(gen.shots.size() >= 8);
  std::vector<hal::InputEvent> ev = gen.events;
  const ShotTruth& s_dup = gen.shots[2];
  const ShotTruth& s_late = gen.shots[4];
  const ShotTruth& s_badch = gen.shots[6];
  // late: the readout of shot 4 arrives 0.7 s after its trigger (timeout and
  // max latency are 0.5 s)
  const std::size_t il = find_readout(ev, s_late.seq);
  REQUIRE(il < ev.size());
  hal::InputEvent late = ev[il];
  ev.erase(ev.begin() + static_cast<std::ptrdiff_t>(il));
  late.readout.t_rx = s_late.t + 700'000'000;
  const std::size_t id = find_readout(ev, s_dup.seq);
  REQUIRE(id < ev.size());
  hal::InputEvent dup = ev[id];
  std::vector<hal::InputEvent> extra = {late, dup};
  dup.readout.t_rx += 3'000'000;  // a second copy 3 ms later, after the shot was used
  extra.push_back(dup);
  extra.push_back(ev_readout(s_dup.t + 100'000'000, 999'999, 0, 0.2, 1e4));  // never triggered
  const std::size_t ib = find_readout(ev, s_badch.seq);
  REQUIRE(ib < ev.size());
  hal::InputEvent badch = ev[ib];
  badch.readout.channel = 3;
  badch.readout.t_rx += 1'000'000;
  extra.push_back(badch);
  Run run{EngineConfig{}};
  run.feed(merged(ev, extra));
  run.eng.flush();
  const EngineCounters& c = run.eng.counters();
  CHECK(c.readouts_received == gen.shots.size() + 4);
  CHECK(c.readouts_duplicate == 2);
  CHECK(c.readouts_no_trigger == 1);
  CHECK(c.readouts_late == 1);
  CHECK(c.readouts_bad_channel == 1);
  CHECK(c.readouts_matched == gen.shots.size() - 1);
  check_sums(c);
  CHECK(run.shots_with_seq(s_dup.seq) == 1);
  REQUIRE(run.shot(s_dup.seq) != nullptr);
  CHECK(run.shot(s_dup.seq)->decision == ShotDecision::Accepted);
  REQUIRE(run.shot(s_late.seq) != nullptr);
  CHECK(run.shot(s_late.seq)->decision == ShotDecision::MissingReadout);
  REQUIRE(run.shot(s_badch.seq) != nullptr);
  CHECK(run.shot(s_badch.seq)->decision == ShotDecision::Accepted);
  CHECK(run.shots_with_seq(999'999) == 0);
  CHECK(run.sink.shots.size() == gen.shots.size());
}

TEST_CASE("engine refuses bad readouts and uses the nominal N when a readout carries none", "[engine]") {
  // config.hpp: atoms_nominal is the "N used when a readout carries none";
  // fringe_resolver.hpp: atoms 0 = not reported, the nominal. docs/method.md:
  // a non-finite signal, |S/N| > 1.5, or a negative, fractional or non-finite
  // atom number is bad-readout.
  const GenConfig g = clean_gen(10.0, 118);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev = gen.events;
  ev[find_readout(ev, gen.shots[2].seq)].readout.signal = kNaN;
  ev[find_readout(ev, gen.shots[3].seq)].readout.signal = 1.7;
  ev[find_readout(ev, gen.shots[4].seq)].readout.signal = -kInf;
  ev[find_readout(ev, gen.shots[5].seq)].readout.atoms = kNaN;
  ev[find_readout(ev, gen.shots[6].seq)].readout.atoms = 0.0;  // carries no atom number
  ev[find_readout(ev, gen.shots[7].seq)].readout.atoms = -5.0;
  ev[find_readout(ev, gen.shots[8].seq)].readout.atoms = 0.5;  // fractional
  Run run{EngineConfig{}};
  run.feed(ev);
  run.eng.flush();
  for (int k : {2, 3, 4, 5, 7, 8}) {
    const hal::ShotStatus* s = run.shot(gen.shots[static_cast<std::size_t>(k)].seq);
    REQUIRE(s != nullptr);
    INFO("shot " << k);
    CHECK(s->decision == ShotDecision::RejectedBadReadout);
    CHECK(all_finite(*s));
  }
  const hal::ShotStatus* s6 = run.shot(gen.shots[6].seq);
  REQUIRE(s6 != nullptr);
  CHECK(s6->decision == ShotDecision::Accepted);
  CHECK(s6->a_quantum_sigma == Approx(g.quantum_accel_sigma).epsilon(1e-9));  // nominal N = 1e4
  CHECK(run.eng.counters().readouts_matched == gen.shots.size());
  for (const hal::FusedOutput& o : run.sink.fused) REQUIRE(all_finite(o));
}

TEST_CASE("engine drops a readout that arrives before its shot window ended", "[engine]") {
  // docs/method.md: counted as readouts_no_trigger; the shot then times out.
  const GenConfig g = clean_gen(6.0, 119);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev = gen.events;
  const ShotTruth& st = gen.shots[2];
  const std::size_t i = find_readout(ev, st.seq);
  hal::InputEvent early = ev[i];
  ev.erase(ev.begin() + static_cast<std::ptrdiff_t>(i));
  early.readout.t_rx = st.t + 1'000'000;  // inside [t, t + 2T]
  Run run{EngineConfig{}};
  run.feed(merged(ev, {early}));
  run.eng.flush();
  CHECK(run.eng.counters().readouts_no_trigger == 1);
  REQUIRE(run.shot(st.seq) != nullptr);
  CHECK(run.shot(st.seq)->decision == ShotDecision::MissingReadout);
  check_sums(run.eng.counters());
}

TEST_CASE("engine counts a readout later than max latency while its shot is still open", "[engine]") {
  // readout timeout 0.9 s, max latency 0.5 s: a readout at 0.7 s finds its
  // shot still pending but is too late to use.
  const GenConfig g = clean_gen(8.0, 104);
  const Generated gen = generate(g);
  EngineConfig cfg;
  cfg.timing.readout_timeout_s = 0.9;
  cfg.timing.max_readout_latency_s = 0.5;
  REQUIRE(validate(cfg).ok);
  std::vector<hal::InputEvent> ev = gen.events;
  const ShotTruth& st = gen.shots[3];
  const std::size_t i = find_readout(ev, st.seq);
  hal::InputEvent late = ev[i];
  ev.erase(ev.begin() + static_cast<std::ptrdiff_t>(i));
  late.readout.t_rx = st.t + 700'000'000;
  Run run{cfg};
  run.feed(merged(ev, {late}));
  run.eng.flush();
  CHECK(run.eng.counters().readouts_late == 1);
  CHECK(run.eng.counters().readouts_matched == gen.shots.size() - 1);
  REQUIRE(run.shot(st.seq) != nullptr);
  CHECK(run.shot(st.seq)->decision == ShotDecision::MissingReadout);
  check_sums(run.eng.counters());
}

TEST_CASE("engine ignores trigger glitches and triggers going backwards", "[engine]") {
  const GenConfig g = clean_gen(10.0, 105);
  const Generated gen = generate(g);
  const ShotTruth& s1 = gen.shots[2];
  const ShotTruth& s2 = gen.shots[5];
  std::vector<hal::InputEvent> extra = {
      ev_trigger(s1.t + 100'000'000, 4242),                                   // bounce 0.1 s after
      ev_readout(s1.t + 150'000'000, 4242, 0, 0.3, 1e4),                      // its readout: no trigger
      hal::InputEvent{},                                                       // placeholder, set below
  };
  // An edge stamped before the previous one, delivered 0.1 s after s2.
  extra[2] = ev_trigger(s2.t - 300'000'000, 4343);
  std::vector<hal::InputEvent> ev = gen.events;
  ev = merged(ev, {extra[0], extra[1]});
  // insert the backwards edge right after s2's trigger in delivery order
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (ev[i].kind == hal::InputEvent::Kind::Trigger && ev[i].trigger.seq == s2.seq) {
      ev.insert(ev.begin() + static_cast<std::ptrdiff_t>(i + 1), extra[2]);
      break;
    }
  }
  Run run{EngineConfig{}};
  run.feed(ev);
  run.eng.flush();
  const EngineCounters& c = run.eng.counters();
  CHECK(c.triggers_received == gen.shots.size() + 2);
  CHECK(c.trigger_glitches == 1);
  CHECK(c.triggers_dropped_time == 1);
  CHECK(c.triggers_accepted == gen.shots.size());
  CHECK(c.readouts_no_trigger == 1);
  check_sums(c);
  CHECK(run.shots_with_seq(4242) == 0);
  CHECK(run.shots_with_seq(4343) == 0);
  REQUIRE(run.shot(s1.seq) != nullptr);
  CHECK(run.shot(s1.seq)->decision == ShotDecision::Accepted);  // the first edge is kept
  REQUIRE(run.shot(s2.seq) != nullptr);
  CHECK(run.shot(s2.seq)->decision == ShotDecision::Accepted);
  CHECK(run.sink.shots.size() == gen.shots.size());
}

TEST_CASE("engine closes a shot without readout as MissingReadout after the timeout", "[engine]") {
  const GenConfig g = clean_gen(10.0, 106);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev = gen.events;
  const ShotTruth& st = gen.shots[3];
  ev.erase(ev.begin() + static_cast<std::ptrdiff_t>(find_readout(ev, st.seq)));
  const EngineConfig cfg;
  const hal::TimeNs timeout = to_ns(cfg.timing.readout_timeout_s);
  Run run{cfg};
  hal::TimeNs closed_at = -1;
  for (const hal::InputEvent& e : ev) {
    const std::size_t before = run.shots_with_seq(st.seq);
    run.eng.on_event(e);
    if (before == 0 && run.shots_with_seq(st.seq) == 1) closed_at = event_time(e);
  }
  REQUIRE(closed_at >= 0);
  CHECK(closed_at >= st.t + timeout);
  CHECK(closed_at <= st.t + timeout + 10'000'000);  // on the next classical sample or two
  const hal::ShotStatus* s = run.shot(st.seq);
  REQUIRE(s != nullptr);
  CHECK(s->decision == ShotDecision::MissingReadout);
  CHECK(s->t_trigger == st.t);
  CHECK(run.eng.counters().shot_count(ShotDecision::MissingReadout) == 1);
  // the shots after it are unaffected
  REQUIRE(run.shot(gen.shots[4].seq) != nullptr);
  CHECK(run.shot(gen.shots[4].seq)->decision == ShotDecision::Accepted);
}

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
    // previous value held: no shot in between, so the same a_out as the previous output
    CHECK(o.accel == run.sink.fused[i - 1].accel);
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

TEST_CASE("engine counters add up over a long random stream with faults", "[engine]") {
  GenConfig g = clean_gen(300.0, 110);
  g.faults.classical_nonfinite = 0.004;
  g.faults.classical_range = 0.003;
  g.faults.classical_backwards = 0.003;
  g.faults.classical_saturated = 0.003;
  g.faults.classical_seq_skip = 0.002;
  g.faults.trigger_glitch = 0.06;
  g.faults.trigger_backwards = 0.05;
  g.faults.readout_missing = 0.06;
  g.faults.readout_late = 0.05;
  g.faults.readout_duplicate = 0.06;
  g.faults.readout_no_trigger = 0.06;
  g.faults.readout_bad_channel = 0.05;
  g.faults.readout_bad_signal = 0.06;
  const Generated gen = generate(g);
  const InjectedCounts& in = gen.injected;
  // every kind of fault is present
  REQUIRE(in.classical_nonfinite > 0);
  REQUIRE(in.classical_range > 0);
  REQUIRE(in.classical_backwards > 0);
  REQUIRE(in.classical_saturated > 0);
  REQUIRE(in.trigger_glitches > 0);
  REQUIRE(in.trigger_backwards > 0);
  REQUIRE(in.shots_missing > 0);
  REQUIRE(in.readouts_late > 0);
  REQUIRE(in.readouts_duplicate > 0);
  REQUIRE(in.readouts_no_trigger > 0);
  REQUIRE(in.readouts_bad_channel > 0);
  REQUIRE(in.shots_bad_signal > 0);

  Run run{EngineConfig{}};
  run.feed(gen.events);
  run.eng.flush();
  const EngineCounters& c = run.eng.counters();
  check_sums(c);
  // stream-level counters equal what was injected
  CHECK(c.classical_received == in.classical_events);
  CHECK(c.classical_held_nonfinite == in.classical_nonfinite);
  CHECK(c.classical_held_range == in.classical_range);
  CHECK(c.classical_dropped_time == in.classical_backwards);
  CHECK(c.classical_saturated == in.classical_saturated);
  CHECK(c.classical_seq_gaps >= in.classical_seq_skips);
  CHECK(c.classical_time_gaps == 0);
  CHECK(c.triggers_received == in.trigger_events);
  CHECK(c.triggers_accepted == in.triggers_normal);
  CHECK(c.trigger_glitches == in.trigger_glitches);
  CHECK(c.triggers_dropped_time == in.trigger_backwards);
  CHECK(c.triggers_overflow == 0);
  CHECK(c.readouts_received == in.readout_events);
  CHECK(c.readouts_matched == in.readouts_in_time);
  CHECK(c.readouts_late == in.readouts_late);
  CHECK(c.readouts_duplicate == in.readouts_duplicate);
  CHECK(c.readouts_no_trigger == in.readouts_no_trigger);
  CHECK(c.readouts_bad_channel == in.readouts_bad_channel);
  CHECK(c.events_unconfigured == 0);
  // each accepted trigger ends in exactly one decision; classical faults are
  // kept away from shot windows, so the decisions are known exactly
  CHECK(c.shots_total() == c.triggers_accepted);
  CHECK(c.shot_count(ShotDecision::MissingReadout) == in.shots_missing + in.shots_late);
  CHECK(c.shot_count(ShotDecision::RejectedBadReadout) == in.shots_bad_signal);
  CHECK(c.shot_count(ShotDecision::Accepted) == in.shots_good);
  // outputs: one FusedOutput per sample not dropped, one ShotStatus per accepted trigger
  CHECK(run.sink.fused.size() == c.classical_received - c.classical_dropped_time);
  REQUIRE(run.sink.shots.size() == c.triggers_accepted);
  std::uint64_t hist[static_cast<int>(ShotDecision::kCount)] = {};
  for (const hal::ShotStatus& s : run.sink.shots) ++hist[static_cast<int>(s.decision)];
  for (int d = 0; d < static_cast<int>(ShotDecision::kCount); ++d) {
    INFO("decision " << to_string(static_cast<ShotDecision>(d)));
    CHECK(hist[d] == c.shots[d]);
  }
  std::size_t held = 0;
  for (const hal::FusedOutput& o : run.sink.fused) {
    REQUIRE(all_finite(o));
    held += (o.flags & hal::fused_flags::kHeld) ? 1 : 0;
  }
  CHECK(held == in.classical_nonfinite + in.classical_range);
  // a wrong fringe is never accepted silently
  std::map<std::uint32_t, const ShotTruth*> truth;
  for (const ShotTruth& st : gen.shots) truth[st.seq] = &st;
  for (const hal::ShotStatus& s : run.sink.shots) {
    REQUIRE(all_finite(s));
    if (s.decision != ShotDecision::Accepted) continue;
    REQUIRE(truth.count(s.seq) == 1);
    REQUIRE(s.a_quantum == Approx(truth[s.seq]->a_shot[0]).margin(1e-9));
  }
}

namespace {

// Expected posterior sigma of the total bias after k shots, from the filter's
// own model (docs/method.md): states [b_c, b_gm], P0 = diag(s0^2, gm^2),
// Phi = diag(1, e^{-dt/tau}), Qd = diag(0, gm^2 (1 - e^{-2dt/tau})), H = [1, 1],
// R = sigma_q^2 + sigma_c^2 sum w^2 + sigma_pred^2. With the trigger 1.5 ms
// after a sample, the 2 ms window is centred in a 5 ms interval: w = (0.5, 0.5),
// sum w^2 = 0.5. The covariance recursion does not depend on the data.
std::vector<double> expected_bias_sigma(const EngineConfig& cfg, double sigma_q, std::size_t shots) {
  const double wss = 0.5;
  const double R = sigma_q * sigma_q + cfg.classical.white_sigma * cfg.classical.white_sigma * wss +
                   cfg.classical.prediction_sigma * cfg.classical.prediction_sigma;
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  // The test's own two-state model [b_c, b_gm] (no scale factor): indexed
  // 0, 1 on purpose, independent of the filter's state::Index.
  P(0, 0) = cfg.filter.const_bias_sigma0 * cfg.filter.const_bias_sigma0;
  P(1, 1) = cfg.filter.gm_sigma * cfg.filter.gm_sigma;
  const double e = std::exp(-1.0 / cfg.filter.gm_tau_s);
  const Eigen::RowVector2d H(1.0, 1.0);
  std::vector<double> out;
  bool first = true;
  for (std::size_t k = 0; k < shots; ++k) {
    if (!first) {
      Eigen::Matrix2d F = Eigen::Matrix2d::Identity();
      F(1, 1) = e;
      P = F * P * F.transpose();
      P(1, 1) += cfg.filter.gm_sigma * cfg.filter.gm_sigma * (1.0 - e * e);
    }
    first = false;
    const double S = (H * P * H.transpose())(0, 0) + R;
    const Eigen::Vector2d K = P * H.transpose() / S;
    P = (Eigen::Matrix2d::Identity() - K * H) * P;
    out.push_back(std::sqrt((H * P * H.transpose())(0, 0)));
  }
  return out;
}

}  // namespace

TEST_CASE("engine bias converges to the injected bias within the derived sigma", "[engine][statistical]") {
  const GenConfig g = clean_gen(300.0, 111);
  const Generated gen = generate(g);
  const EngineConfig cfg;
  Run run{cfg};
  run.feed(gen.events);
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == gen.shots.size());
  const std::vector<double> sig = expected_bias_sigma(cfg, g.quantum_accel_sigma, gen.shots.size());
  for (std::size_t k : {std::size_t{10}, std::size_t{100}, std::size_t{200}, gen.shots.size() - 1}) {
    const hal::ShotStatus& s = run.sink.shots[k];
    const ShotTruth& st = gen.shots[k];
    INFO("shot " << k << ": bias " << s.bias << " truth " << st.bias << ", sigma " << s.bias_sigma
                 << " (derived " << sig[k] << ")");
    REQUIRE(s.decision == ShotDecision::Accepted);
    // the filter's sigma is the model's (honest R): within 10 %
    CHECK(s.bias_sigma == Approx(sig[k]).epsilon(0.10));
    // the estimate is within 4 derived sigma of the truth
    CHECK(std::fabs(s.bias - st.bias) <= 4.0 * sig[k]);
  }
  // converged well below the initial 1e-2
  CHECK(sig.back() < 3e-4);

  // Output: a_out = (a_c - b)/(1 + s) for every sample, and its sigma honest:
  // over the last 100 s, mean of ((a_out - a)/sigma)^2 is ~1. The white
  // classical noise dominates (sigma_c 1.4e-3 vs bias sigma ~1e-4), so the
  // mean of 20000 near-independent chi2(1) values has sd ~ sqrt(2/20000) = 0.01;
  // the shared bias error adds < 1 %. Accept [0.9, 1.1].
  REQUIRE(run.sink.fused.size() == gen.sample_t.size());
  double sum = 0.0;
  std::size_t n = 0;
  std::size_t ci = 0;
  for (std::size_t i = 0; i < run.sink.fused.size(); ++i) {
    const hal::FusedOutput& o = run.sink.fused[i];
    while (gen.events[ci].kind != hal::InputEvent::Kind::Classical) ++ci;
    const hal::ClassicalSample& cs = gen.events[ci++].classical;
    REQUIRE(o.t == cs.t);
    REQUIRE(o.seq == cs.seq);
    REQUIRE(o.accel == Approx((cs.accel - o.bias) / (1.0 + o.scale_factor)).epsilon(1e-13).margin(1e-12));
    if (o.t >= g.t_start_ns + 200 * kNsPerS) {
      const double e = (o.accel - gen.sample_truth[i]) / o.accel_sigma;
      sum += e * e;
      ++n;
    }
  }
  const double m = sum / static_cast<double>(n);
  INFO("mean normalised squared output error " << m << " over " << n);
  CHECK(m > 0.9);
  CHECK(m < 1.1);
}

TEST_CASE("engine in paper mode: nearest raw sample, nothing rejected, a_out = a_c - b", "[engine]") {
  const GenConfig g = clean_gen(120.0, 112);
  const Generated gen = generate(g);
  const EngineConfig cfg = paper_config();
  REQUIRE(validate(cfg).ok);
  Run run{cfg};
  run.feed(gen.events);
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == gen.shots.size());
  for (const hal::ShotStatus& s : run.sink.shots) REQUIRE(s.decision == ShotDecision::Accepted);
  const hal::ShotStatus& last = run.sink.shots.back();
  INFO("paper mode bias " << last.bias << " truth " << gen.shots.back().bias << " sigma " << last.bias_sigma);
  CHECK(std::fabs(last.bias - gen.shots.back().bias) <= 4.0 * last.bias_sigma);
  CHECK(last.bias_sigma < 5e-4);
  std::size_t ci = 0;
  for (const hal::FusedOutput& o : run.sink.fused) {
    while (gen.events[ci].kind != hal::InputEvent::Kind::Classical) ++ci;
    const hal::ClassicalSample& cs = gen.events[ci++].classical;
    REQUIRE(o.accel == Approx(cs.accel - o.bias).epsilon(1e-13).margin(1e-12));  // eq 3.5
  }
}

TEST_CASE("an unconfigured engine refuses and counts every input", "[engine]") {
  const GenConfig g = clean_gen(5.0, 113);
  const Generated gen = generate(g);
  EngineConfig cfg;
  cfg.atom.half_interrogation_s = -1.0;
  REQUIRE_FALSE(validate(cfg).ok);
  Run run{cfg};
  CHECK_FALSE(run.eng.configured());
  run.feed(gen.events);
  // the typed entry points too
  run.eng.on_classical(gen.events.front().classical);
  run.eng.on_trigger(hal::ShotTrigger{g.t_start_ns, 1});
  run.eng.on_readout(hal::ShotReadout{g.t_start_ns, 1, 0, 0.1, 1e4});
  run.eng.flush();
  CHECK(run.sink.fused.empty());
  CHECK(run.sink.shots.empty());
  const EngineCounters& c = run.eng.counters();
  CHECK(c.events_unconfigured == gen.events.size() + 3);
  CHECK(c.classical_accepted == 0);
  CHECK(c.triggers_accepted == 0);
  CHECK(c.readouts_matched == 0);
  CHECK(c.shots_total() == 0);
}

TEST_CASE("engine drops triggers when every shot slot is busy", "[engine]") {
  // min trigger period 0.05 s: five edges 0.1 s apart with no readouts; the
  // first times out only at 0.5 s, so the fifth finds all 4 slots busy.
  const GenConfig g = clean_gen(4.0, 114);
  GenConfig g2 = g;
  g2.first_shot_s = 100.0;
  const Generated gen = generate(g2);
  EngineConfig cfg;
  cfg.timing.min_trigger_period_s = 0.05;
  REQUIRE(validate(cfg).ok);
  std::vector<hal::InputEvent> extra;
  const hal::TimeNs t0 = g.t_start_ns + 1'001'500'000;
  for (int i = 0; i < 5; ++i) extra.push_back(ev_trigger(t0 + i * 100'000'000, static_cast<std::uint32_t>(60 + i)));
  Run run{cfg};
  run.feed(merged(gen.events, extra));
  run.eng.flush();
  const EngineCounters& c = run.eng.counters();
  CHECK(c.triggers_overflow == 1);
  CHECK(c.triggers_accepted == 4);
  CHECK(c.shot_count(ShotDecision::MissingReadout) == 4);
  CHECK(run.sink.shots.size() == 4);
  CHECK(run.shots_with_seq(64) == 0);
  check_sums(c);
}

TEST_CASE("flush closes pending shots", "[engine]") {
  const GenConfig g = clean_gen(3.0, 115);
  GenConfig g2 = g;
  g2.first_shot_s = 100.0;
  const Generated gen = generate(g2);
  Run run{EngineConfig{}};
  run.feed(gen.events);
  const hal::TimeNs tl = gen.sample_t.back();
  run.eng.on_trigger(hal::ShotTrigger{tl - 100'000'000, 77});
  CHECK(run.sink.shots.empty());
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == 1);
  CHECK(run.sink.shots[0].seq == 77);
  CHECK(run.sink.shots[0].decision == ShotDecision::MissingReadout);
  run.eng.flush();
  CHECK(run.sink.shots.size() == 1);
  CHECK(run.eng.counters().shots_total() == 1);
}

TEST_CASE("engine flags missing quantum aiding", "[engine]") {
  // No readouts between 5 s and 20 s: after aiding_timeout_s (10 s) without an
  // accepted shot the outputs say so; the flag clears after the next accepted shot.
  const GenConfig g = clean_gen(30.0, 116);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev;
  for (const hal::InputEvent& e : gen.events) {
    if (e.kind == hal::InputEvent::Kind::Readout && e.readout.t_rx > g.t_start_ns + 5 * kNsPerS &&
        e.readout.t_rx < g.t_start_ns + 20 * kNsPerS)
      continue;
    ev.push_back(e);
  }
  Run run{EngineConfig{}};
  run.feed(ev);
  run.eng.flush();
  hal::TimeNs last_ok = 0;
  for (const ShotTruth& st : gen.shots)
    if (st.t < g.t_start_ns + 5 * kNsPerS) last_ok = st.t;
  for (const hal::FusedOutput& o : run.sink.fused) {
    const bool flagged = (o.flags & hal::fused_flags::kNoQuantumAiding) != 0;
    if (o.t > g.t_start_ns + 3 * kNsPerS && o.t < last_ok + 9 * kNsPerS) REQUIRE_FALSE(flagged);
    if (o.t > last_ok + 11 * kNsPerS && o.t < g.t_start_ns + 20 * kNsPerS) REQUIRE(flagged);
    if (o.t > g.t_start_ns + 22 * kNsPerS) REQUIRE_FALSE(flagged);
  }
}

TEST_CASE("engine restores a checkpointed filter state", "[engine]") {
  Run run{EngineConfig{}};
  BiasFilter::Vec x(1e-3, 2e-4, 0.0);
  BiasFilter::Mat P = BiasFilter::Mat::Zero();
  P(state::kConstBias, state::kConstBias) = 1e-8;
  P(state::kGmBias, state::kGmBias) = 4e-9;
  run.eng.restore_filter(x, P);
  CHECK(run.eng.filter().state() == x);
  CHECK(run.eng.filter().covariance() == P);
  CHECK(run.eng.filter().bias() == Approx(1.2e-3).epsilon(1e-15));
}

TEST_CASE("engine with two quadrature interferometers", "[engine]") {
  GenConfig g = clean_gen(200.0, 117);
  g.channels = 2;
  g.amp = 1.0;  // sweeps +-16 rad of phase: both channels cross many peaks
  g.freq_hz = 0.01;
  const Generated gen = generate(g);
  const double sq = g.quantum_accel_sigma;
  std::map<std::uint32_t, const ShotTruth*> truth;
  for (const ShotTruth& st : gen.shots) truth[st.seq] = &st;

  for (DualCombine mode : {DualCombine::Switch, DualCombine::Weighted}) {
    DYNAMIC_SECTION((mode == DualCombine::Switch ? "switch" : "weighted")) {
      EngineConfig cfg;
      cfg.atom.channels = 2;
      cfg.atom.phi0_rad[0] = 0.0;
      cfg.atom.phi0_rad[1] = kPi / 2;
      cfg.dual = mode;
      REQUIRE(validate(cfg).ok);
      Run run{cfg};
      run.feed(gen.events);
      run.eng.flush();
      REQUIRE(run.sink.shots.size() == gen.shots.size());
      CHECK(run.eng.counters().readouts_matched == 2 * gen.shots.size());
      std::size_t accepted = 0, both = 0;
      for (std::size_t k = 0; k < run.sink.shots.size(); ++k) {
        const hal::ShotStatus& s = run.sink.shots[k];
        const ShotTruth& st = *truth.at(s.seq);
        INFO("shot " << k << " S0 = " << st.signal[0] << " S1 = " << st.signal[1] << " mask "
                     << static_cast<int>(s.channel_mask) << " decision " << to_string(s.decision));
        if (k >= 10) REQUIRE(s.decision == ShotDecision::Accepted);
        if (s.decision != ShotDecision::Accepted) continue;
        ++accepted;
        if (mode == DualCombine::Switch) {
          // the paper's rule: the channel on the linear part, |S| < sqrt(2)/2
          const int expect = std::fabs(st.signal[0]) < std::fabs(st.signal[1]) ? 0 : 1;
          REQUIRE((s.channel_mask == 1 || s.channel_mask == 2));
          if (std::fabs(std::fabs(st.signal[0]) - std::fabs(st.signal[1])) > 1e-3)
            CHECK(s.channel_mask == (1 << expect));
          const int used = s.channel_mask == 1 ? 0 : 1;
          CHECK(s.a_quantum == Approx(st.a_shot[used]).margin(1e-9));
          CHECK(s.a_quantum_sigma == Approx(sq).epsilon(1e-6));
        } else {
          REQUIRE(s.channel_mask != 0);
          const double c0 = std::sqrt(std::fmax(0.0, 1.0 - st.signal[0] * st.signal[0]));
          const double c1 = std::sqrt(std::fmax(0.0, 1.0 - st.signal[1] * st.signal[1]));
          if (k >= 10 && c0 > 0.3 && c1 > 0.3) CHECK(s.channel_mask == 3);
          if (s.channel_mask == 3) {
            ++both;
            // equal variances (acceleration model): the inverse-variance mean
            CHECK(s.a_quantum == Approx(0.5 * (st.a_shot[0] + st.a_shot[1])).margin(1e-9));
            CHECK(s.a_quantum_sigma == Approx(sq / std::sqrt(2.0)).epsilon(1e-6));
          } else {
            const int used = s.channel_mask == 1 ? 0 : 1;
            CHECK(s.a_quantum == Approx(st.a_shot[used]).margin(1e-9));
            CHECK(s.a_quantum_sigma == Approx(sq).epsilon(1e-6));
          }
        }
      }
      CHECK(accepted >= gen.shots.size() * 95 / 100);
      if (mode == DualCombine::Weighted) CHECK(both > gen.shots.size() / 2);
      const hal::ShotStatus& last = run.sink.shots.back();
      CHECK(std::fabs(last.bias - truth.at(last.seq)->bias) <= 4.0 * last.bias_sigma);
      check_sums(run.eng.counters());
    }
  }
}
