// EventAssembler's readout resync (event_assembler.hpp): readouts matched to
// triggers by time as well as by counter; a misnumbered trigger edge costs a
// bounded number of readouts, then the sensor's numbering is adopted.
#include <catch2/catch.hpp>

#include <cstdint>
#include <vector>

#include "qfusion/protocol/event_assembler.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;

namespace {

const FrameIds kIds{};
constexpr hal::TimeNs kS = 1'000'000'000;
constexpr hal::TimeNs kLatency = 22'000'000;  // readout 2T + 20 ms after its trigger

// The example configuration's rule: 1 s cycle, glitches below 0.2 s, pairing
// window 2 ms .. 0.5 s.
TriggerConfig rule(std::uint32_t resync_after = 2) {
  TriggerConfig t;
  t.cycle_ns = kS;
  t.min_cycle_ns = 200'000'000;
  t.readout_min_ns = 2'000'000;
  t.readout_max_ns = 500'000'000;
  t.resync_after = resync_after;
  return t;
}

GpioEdge edge(hal::TimeNs t) {
  GpioEdge e{};
  e.t = t;
  e.type = EdgeType::Rising;
  set_chip(e, "gpiochip0");
  return e;
}

struct Readout {
  bool delivered = false;
  std::uint32_t seq = 0;
};

class Bench {
 public:
  explicit Bench(const TriggerConfig& t) : a(kIds, t), enc(kIds) {}
  // The trigger seq the assembler gave, or -1 if none.
  std::int64_t trigger(hal::TimeNs t) {
    const AssembledItem it = a.process_edge(edge(t));
    return it.has_event ? static_cast<std::int64_t>(it.event.trigger.seq) : -1;
  }
  Readout readout(hal::TimeNs t, std::uint32_t counter, std::uint8_t ch = 0) {
    hal::ShotReadout r;
    r.seq = counter;
    r.channel = ch;
    r.signal = 0.25;
    r.atoms = 1000;
    const AssembledItem it = a.process_frame(enc.readout(r), t, hal::TimeSource::Kernel);
    REQUIRE(it.reject == Reject::None);
    Readout out;
    out.delivered = it.has_event;
    if (it.has_event) {
      REQUIRE(it.event.kind == hal::InputEvent::Kind::Readout);
      out.seq = it.event.readout.seq;
    }
    return out;
  }
  // A regular cycle: the edge at `t`, its readout with the sensor's counter.
  Readout cycle(hal::TimeNs t, std::uint32_t counter) {
    trigger(t);
    return readout(t + kLatency, counter);
  }
  EventAssembler a;
  Encoder enc;
};

}  // namespace

TEST_CASE("a late edge taken for a missed cycle: one readout withheld, then the sensor's numbering") {
  Bench b(rule());
  for (std::uint32_t k = 0; k < 5; ++k) {
    const Readout r = b.cycle(k * kS, k);
    CHECK(r.delivered);
    CHECK(r.seq == k);
  }
  // Cycle 5 runs 0.577 s late: gap 1.577 cycles, numbered 6.
  CHECK(b.trigger(5 * kS + 577'000'000) == 6);
  const Readout r5 = b.readout(5 * kS + 577'000'000 + kLatency, 5);
  CHECK_FALSE(r5.delivered);  // counter 5, time says trigger 6: withheld
  CHECK(b.a.trigger_counters().readouts_withheld == 1);
  CHECK(b.a.trigger_counters().resyncs == 0);
  // Cycle 6 (numbered 7): the late edge 0.445 s back is also in the window,
  // the delay last agreed on (22 ms) picks the right one; second mismatch by
  // the same offset on another trigger: resync.
  CHECK(b.trigger(6 * kS) == 7);
  const Readout r6 = b.readout(6 * kS + kLatency, 6);
  CHECK(r6.delivered);
  CHECK(r6.seq == 7);
  CHECK(b.a.trigger_counters().resyncs == 1);
  CHECK(b.a.trigger_counters().readout_mismatches == 2);
  CHECK(b.a.readout_offset() == -1);
  for (std::uint32_t k = 7; k < 300; ++k) {  // and it holds, across the 8-bit counter wrap
    const Readout r = b.cycle(k * kS, k);
    CHECK(r.delivered);
    CHECK(r.seq == k + 1);
  }
  CHECK(b.a.trigger_counters().resyncs == 1);
  CHECK(b.a.trigger_counters().readout_mismatches == 2);
}

TEST_CASE("an extra edge beyond the glitch filter: resync back onto the sensor's counter") {
  Bench b(rule());
  for (std::uint32_t k = 0; k < 3; ++k) b.cycle(k * kS, k);
  CHECK(b.trigger(2 * kS + 300'000'000) == 3);  // spurious, 0.3 s after edge 2
  CHECK(b.trigger(3 * kS) == 4);
  CHECK_FALSE(b.readout(3 * kS + kLatency, 3).delivered);
  CHECK(b.cycle(4 * kS, 4).seq == 5);
  CHECK(b.a.readout_offset() == -1);
  CHECK(b.cycle(5 * kS, 5).seq == 6);
}

TEST_CASE("a daemon started while the sensor runs adopts its counter") {
  Bench b(rule());
  // First edge numbered 0, the sensor is at cycle 57.
  CHECK_FALSE(b.cycle(0, 57).delivered);
  const Readout r = b.cycle(kS, 58);
  CHECK(r.delivered);
  CHECK(r.seq == 1);
  CHECK(b.a.readout_offset() == 57);
  CHECK(b.cycle(2 * kS, 59).seq == 2);
}

TEST_CASE("a missed edge keeps the numbering: its readout has no trigger in time and says nothing") {
  Bench b(rule());
  for (std::uint32_t k = 0; k < 3; ++k) b.cycle(k * kS, k);
  const Readout lost = b.readout(3 * kS + kLatency, 3);  // edge 3 never came
  CHECK(lost.delivered);                                 // the engine counts it (no trigger)
  CHECK(lost.seq == 3);
  CHECK(b.trigger(4 * kS) == 4);  // gap 2 cycles: one missed
  CHECK(b.readout(4 * kS + kLatency, 4).seq == 4);
  CHECK(b.a.trigger_counters().readout_mismatches == 0);
  CHECK(b.a.trigger_counters().resyncs == 0);
}

TEST_CASE("one odd readout does not change the numbering, and an agreeing one ends the run") {
  Bench b(rule());
  for (std::uint32_t k = 0; k < 3; ++k) b.cycle(k * kS, k);
  // Readout 3 held up 1.1 s, into cycle 4's window; readout 4 lost.
  b.trigger(4 * kS);
  CHECK_FALSE(b.readout(4 * kS + 100'000'000, 3).delivered);
  CHECK(b.a.trigger_counters().readouts_withheld == 1);
  CHECK(b.cycle(5 * kS, 5).seq == 5);  // agrees: the run is over
  // The same once more: a run of one again, never two in a row.
  b.trigger(6 * kS);
  b.trigger(7 * kS);
  CHECK_FALSE(b.readout(7 * kS + 100'000'000, 6).delivered);
  CHECK(b.cycle(8 * kS, 8).seq == 8);
  CHECK(b.a.trigger_counters().resyncs == 0);
  CHECK(b.a.readout_offset() == 0);
}

TEST_CASE("the two channels of one shot are one partner, not two") {
  Bench b(rule());
  for (std::uint32_t k = 0; k < 3; ++k) b.cycle(k * kS, k);
  b.trigger(3 * kS + 600'000'000);  // numbered 4: 1.6 cycles after edge 2
  CHECK_FALSE(b.readout(3 * kS + 600'000'000 + kLatency, 3, 0).delivered);
  CHECK_FALSE(b.readout(3 * kS + 600'000'000 + kLatency + 100'000, 3, 1).delivered);
  CHECK(b.a.trigger_counters().resyncs == 0);
  b.trigger(4 * kS);
  const Readout c0 = b.readout(4 * kS + kLatency, 4, 0);
  const Readout c1 = b.readout(4 * kS + kLatency + 100'000, 4, 1);
  CHECK(c0.delivered);
  CHECK(c1.delivered);
  CHECK(c0.seq == 5);
  CHECK(c1.seq == 5);
  CHECK(b.a.trigger_counters().resyncs == 1);
}

TEST_CASE("without a learned delay two triggers in the window are no evidence") {
  Bench b(rule());
  b.trigger(0);
  b.trigger(300'000'000);                                       // both within 0.5 s of the readout
  const Readout r = b.readout(300'000'000 + kLatency, 7);       // counter fits neither
  CHECK(r.delivered);
  CHECK(r.seq == 7);
  CHECK(b.a.trigger_counters().readout_mismatches == 0);
}

TEST_CASE("resync_after = 0 or no pairing window: readouts pass as decoded") {
  for (const TriggerConfig& t : {rule(0), TriggerConfig{}}) {
    Bench b(t);
    b.trigger(0);
    CHECK(b.readout(kLatency, 57).seq == 57);
    b.trigger(kS);
    CHECK(b.readout(kS + kLatency, 58).seq == 58);
    CHECK(b.a.trigger_counters().resyncs == 0);
    CHECK(b.a.trigger_counters().readout_mismatches == 0);
  }
}

TEST_CASE("resync_after = 1: the first mismatching readout is already re-paired") {
  Bench b(rule(1));
  b.cycle(0, 0);
  CHECK(b.trigger(kS + 577'000'000) == 2);
  const Readout r = b.readout(kS + 577'000'000 + kLatency, 1);
  CHECK(r.delivered);
  CHECK(r.seq == 2);
  CHECK(b.a.trigger_counters().readouts_withheld == 0);
}

TEST_CASE("stamps far out of range take no part in the time match") {
  Bench b(rule());
  b.trigger(INT64_MIN + 5);
  b.trigger(INT64_MAX - 5);
  const Readout r = b.readout(INT64_MIN + 1'000'000, 3);  // no overflow, no evidence
  CHECK(r.delivered);
  CHECK(b.a.trigger_counters().readout_mismatches == 0);
}
