// Engine on synthetic HAL events (tests/support/event_gen): pairing triggers
// and readouts, every readout and trigger fault and its counter, timeouts,
// shot slots and flush.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "engine_helpers.hpp"
#include "engine_run.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;

TEST_CASE("engine pairs triggers and readouts by seq and resolves the right fringe", "[engine]") {
  const GenConfig g = clean_gen(30.0, 101);
  const Generated gen = generate(g);
  Run run{known_model_config()};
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
  EngineConfig cfg = known_model_config();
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
  Run run{known_model_config()};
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
  Run run{known_model_config()};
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
  Run run{known_model_config()};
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
  EngineConfig cfg = known_model_config();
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
  Run run{known_model_config()};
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
  const EngineConfig cfg = known_model_config();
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

TEST_CASE("engine drops triggers when every shot slot is busy", "[engine]") {
  // min trigger period 0.05 s: five edges 0.1 s apart with no readouts; the
  // first times out only at 0.5 s, so the fifth finds all 4 slots busy.
  const GenConfig g = clean_gen(4.0, 114);
  GenConfig g2 = g;
  g2.first_shot_s = 100.0;
  const Generated gen = generate(g2);
  EngineConfig cfg = known_model_config();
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
  Run run{known_model_config()};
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
