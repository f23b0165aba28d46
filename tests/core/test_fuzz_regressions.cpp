// Regression tests for what the fuzz_engine target found (docs/fuzzing.md).
// The inputs are also replayed by the fuzz preset from
// tests/fuzz/regressions/fuzz_engine/.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>

#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion;
using namespace qfusion::testsupport;

namespace {

constexpr hal::TimeNs kMax = std::numeric_limits<hal::TimeNs>::max();
constexpr hal::TimeNs kMin = std::numeric_limits<hal::TimeNs>::min();
constexpr hal::TimeNs kEdge = (hal::TimeNs{1} << 62) - 1;  // the engine's time range

hal::ShotTrigger trigger(hal::TimeNs t, std::uint32_t seq) {
  hal::ShotTrigger tr;
  tr.t = t;
  tr.seq = seq;
  return tr;
}

hal::ClassicalSample sample(hal::TimeNs t, std::uint32_t seq) {
  hal::ClassicalSample s;
  s.t = t;
  s.seq = seq;
  s.accel = 1.0;
  return s;
}

}  // namespace

// Finding 1: trig.t - last_trigger_t_ overflowed int64 (UBSan: signed
// integer overflow in Engine::on_trigger) for -8.36e18 followed by 5.65e18.
TEST_CASE("fuzz regression: hostile trigger times are dropped, not subtracted", "[engine][fuzz]") {
  RecordingSink sink;
  core::Engine e(core::EngineConfig{}, sink);
  REQUIRE(e.configured());
  e.on_trigger(trigger(-8358625901626831498, 0));
  e.on_trigger(trigger(5652580697185976639, 1));
  e.on_trigger(trigger(kMax, 2));
  CHECK(e.counters().triggers_received == 3);
  CHECK(e.counters().triggers_dropped_time == 3);
  CHECK(e.counters().triggers_accepted == 0);
  // A normal trigger afterwards is still accepted and closes as missing.
  e.on_trigger(trigger(1'000'000'000, 3));
  CHECK(e.counters().triggers_accepted == 1);
  e.flush();
  REQUIRE(sink.shots.size() == 1);
  CHECK(sink.shots[0].decision == hal::ShotDecision::MissingReadout);
  CHECK(all_finite(sink.shots[0]));
}

TEST_CASE("fuzz regression: classical samples and readouts beyond +-2^62 ns are refused and counted",
          "[engine][fuzz]") {
  RecordingSink sink;
  core::Engine e(core::EngineConfig{}, sink);
  e.on_classical(sample(kMin, 0));
  e.on_classical(sample(kMax, 1));
  CHECK(e.counters().classical_dropped_time == 2);
  CHECK(sink.fused.empty());

  // The edges of the range are accepted; their difference (2^63 - 2) fits.
  e.on_classical(sample(-kEdge, 2));
  e.on_classical(sample(kEdge, 3));
  CHECK(e.counters().classical_accepted == 2);
  CHECK(e.counters().classical_time_gaps == 1);
  REQUIRE(sink.fused.size() == 2);
  for (const auto& o : sink.fused) CHECK(all_finite(o));

  hal::ShotReadout r;
  r.t_rx = kMin;
  e.on_readout(r);
  r.t_rx = kMax;
  e.on_readout(r);
  CHECK(e.counters().readouts_received == 2);
  CHECK(e.counters().readouts_no_trigger == 2);
}
