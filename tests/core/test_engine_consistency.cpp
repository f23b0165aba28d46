// Engine counters against what was injected: a long random stream with
// every fault kind, and an unconfigured engine that refuses every input.
#include <catch2/catch.hpp>

#include <cstdint>
#include <map>
#include <vector>

#include "engine_helpers.hpp"
#include "engine_run.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;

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

  Run run{known_model_config()};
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

TEST_CASE("an unconfigured engine refuses and counts every input", "[engine]") {
  const GenConfig g = clean_gen(5.0, 113);
  const Generated gen = generate(g);
  EngineConfig cfg = known_model_config();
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
