// EventAssembler: time ordering with the tie rule, watermark, CAN time
// flooring, the trigger rule (glitch, backwards, missing), frames_before,
// readout seq matching against the assembler's trigger seqs, capacity.
#include <catch2/catch.hpp>

#include <limits>
#include <vector>

#include "qfusion/protocol/event_assembler.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;

namespace {

const FrameIds kIds{};

CanFrame classical_frame(Encoder& enc, hal::TimeNs t, std::uint32_t seq) {
  hal::ClassicalSample s;
  s.t = t;
  s.seq = seq;
  s.accel = 0.001 * seq;
  return enc.classical(s);
}

CanFrame readout_frame(Encoder& enc, std::uint32_t seq, std::uint8_t ch = 0) {
  hal::ShotReadout r;
  r.seq = seq;
  r.channel = ch;
  r.signal = 0.3;
  r.atoms = 1000;
  return enc.readout(r);
}

GpioEdge edge(hal::TimeNs t, EdgeType type = EdgeType::Rising) {
  GpioEdge e{};
  e.t = t;
  e.type = type;
  set_chip(e, "gpiochip0");
  return e;
}

std::vector<AssembledItem> drain(EventAssembler& a, hal::TimeNs watermark = INT64_MAX) {
  std::vector<AssembledItem> v;
  AssembledItem it;
  while (a.pop(watermark, it)) v.push_back(it);
  return v;
}

}  // namespace

TEST_CASE("quantise_can_time floors to microseconds") {
  CHECK(quantise_can_time(0) == 0);
  CHECK(quantise_can_time(999) == 0);
  CHECK(quantise_can_time(1000) == 1000);
  CHECK(quantise_can_time(123456789) == 123456000);
  CHECK(quantise_can_time(-1) == -1000);
  CHECK(quantise_can_time(-1000) == -1000);
  CHECK(quantise_can_time(-1001) == -2000);
}

TEST_CASE("quantise_can_time at the ends of the int64 range (hostile stamps) stays defined") {
  // Found by fuzz_assembler: the floor of INT64_MIN overflowed (UBSan in the
  // asan and fuzz presets). The lowest stamps go to the lowest representable
  // multiple of 1 us; the highest floor normally.
  constexpr hal::TimeNs kMin = std::numeric_limits<hal::TimeNs>::min();
  constexpr hal::TimeNs kMax = std::numeric_limits<hal::TimeNs>::max();
  const hal::TimeNs lowest = kMin + 808;  // -9223372036854775000; INT64_MIN = that - 808
  CHECK(lowest % kCanTimeQuantumNs == 0);
  CHECK(quantise_can_time(kMin) == lowest);
  CHECK(quantise_can_time(kMin + 1) == lowest);
  CHECK(quantise_can_time(lowest) == lowest);
  CHECK(quantise_can_time(lowest + 1) == lowest);
  CHECK(quantise_can_time(lowest - 1) == lowest);
  CHECK(quantise_can_time(kMax) == kMax - kMax % kCanTimeQuantumNs);
}

TEST_CASE("assembler orders by time, then classical < edge < other frames, then arrival") {
  Encoder enc(kIds);
  EventAssembler a(kIds);
  // One "wakeup" worth of input, pushed out of order.
  REQUIRE(a.push_frame(readout_frame(enc, 0), 5'000'000, hal::TimeSource::Kernel));      // rank 2
  REQUIRE(a.push_frame(classical_frame(enc, 5'000'000, 1), 5'000'400, hal::TimeSource::Kernel));  // floors to 5'000'000
  REQUIRE(a.push_edge(edge(5'000'000)));                                                   // rank 1
  REQUIRE(a.push_frame(classical_frame(enc, 0, 0), 1'000'000, hal::TimeSource::Kernel));
  CHECK(a.buffered() == 4);
  // Watermark: only what is not after it.
  std::vector<AssembledItem> v = drain(a, 4'999'999);
  REQUIRE(v.size() == 1);
  CHECK(v[0].kind == AssembledItem::Kind::Frame);
  CHECK(v[0].t == 1'000'000);
  CHECK(v[0].event.classical.seq == 0);
  v = drain(a);
  REQUIRE(v.size() == 3);
  CHECK(v[0].kind == AssembledItem::Kind::Frame);
  CHECK(v[0].t == 5'000'000);  // the floored classical stamp
  CHECK(v[0].event.kind == hal::InputEvent::Kind::Classical);
  CHECK(v[0].event.classical.t == 5'000'000);
  CHECK(v[1].kind == AssembledItem::Kind::Edge);
  CHECK(v[1].event.kind == hal::InputEvent::Kind::Trigger);
  CHECK(v[1].edge.frames_before == 2);
  CHECK(v[2].event.kind == hal::InputEvent::Kind::Readout);
  CHECK(v[2].event.readout.seq == 0);  // matched against the trigger processed just before
  CHECK(a.frames_processed() == 3);
  CHECK(a.buffered() == 0);
}

TEST_CASE("equal keys keep arrival order") {
  Encoder enc(kIds);
  EventAssembler a(kIds);
  for (std::uint32_t i = 0; i < 50; ++i) {
    CanFrame f{};
    f.id = 0x300 + i;  // unknown ids, same rank
    f.dlc = 8;
    REQUIRE(a.push_frame(f, 777'000, hal::TimeSource::User));
  }
  const auto v = drain(a);
  REQUIRE(v.size() == 50);
  for (std::uint32_t i = 0; i < 50; ++i) {
    CHECK(v[i].frame.id == 0x300 + i);
    CHECK(v[i].reject == Reject::UnknownId);
    CHECK_FALSE(v[i].has_event);
  }
  CHECK(a.decode_counters().rejected[static_cast<int>(Reject::UnknownId)] == 50);
}

TEST_CASE("trigger rule: numbering, glitch, backwards, missing, falling") {
  TriggerConfig tc;
  tc.cycle_ns = 1'000'000'000;
  tc.min_cycle_ns = 200'000'000;
  EventAssembler a(kIds, tc);
  auto one = [&](const GpioEdge& e) { return a.process_edge(e); };
  AssembledItem it = one(edge(10'000'000'000));
  CHECK(it.verdict == EdgeVerdict::Trigger);
  CHECK(it.has_event);
  CHECK(it.edge.seq == 0);
  CHECK(it.event.trigger.seq == 0);
  CHECK(it.event.trigger.t == 10'000'000'000);
  it = one(edge(11'000'000'000));
  CHECK(it.edge.seq == 1);
  // Double trigger 50 ms later: glitch, no seq consumed.
  it = one(edge(11'050'000'000));
  CHECK(it.verdict == EdgeVerdict::Glitch);
  CHECK_FALSE(it.has_event);
  CHECK(it.edge.seq == 1);
  // Backwards.
  it = one(edge(10'500'000'000));
  CHECK(it.verdict == EdgeVerdict::Backwards);
  CHECK_FALSE(it.has_event);
  // Falling edges are ignored.
  it = one(edge(11'100'000'000, EdgeType::Falling));
  CHECK(it.verdict == EdgeVerdict::Ignored);
  CHECK_FALSE(it.has_event);
  // Two cycles missed: seq jumps to 4.
  it = one(edge(14'000'000'000));
  CHECK(it.verdict == EdgeVerdict::Trigger);
  CHECK(it.edge.seq == 4);
  it = one(edge(15'000'000'000));
  CHECK(it.edge.seq == 5);
  // 1.4 cycles: below the missing factor, next seq.
  it = one(edge(16'400'000'000));
  CHECK(it.edge.seq == 6);
  const TriggerCounters& c = a.trigger_counters();
  CHECK(c.edges == 7);
  CHECK(c.accepted == 5);
  CHECK(c.glitches == 1);
  CHECK(c.backwards == 1);
  CHECK(c.missing == 2);
  CHECK(c.gap_events == 1);
  CHECK(c.falling == 1);
  // A caller's seq is ignored.
  GpioEdge e = edge(17'400'000'000);
  e.seq = 1000;
  CHECK(one(e).edge.seq == 7);
}

TEST_CASE("readouts pair with the sensor's cycle numbering across missed triggers") {
  TriggerConfig tc;
  tc.cycle_ns = 1'000'000'000;
  tc.min_cycle_ns = 200'000'000;
  Encoder enc(kIds);
  EventAssembler a(kIds, tc);
  // Shots 0, 1, (2 and 3 lost on the GPIO line), 4; each readout carries the
  // sensor's shot number.
  for (std::uint32_t shot : {0u, 1u, 4u}) {
    const hal::TimeNs t = 1'000'000'000LL * (shot + 1);
    REQUIRE(a.push_edge(edge(t)));
    REQUIRE(a.push_frame(readout_frame(enc, shot), t + 30'000'000, hal::TimeSource::Kernel));
  }
  const auto v = drain(a);
  REQUIRE(v.size() == 6);
  CHECK(v[4].edge.seq == 4);
  CHECK(v[5].event.readout.seq == 4);
  CHECK(a.decode_counters().readout_gaps == 2);
  // Without the missing-trigger rule the numbering would slip.
  EventAssembler b(kIds);
  for (std::uint32_t shot : {0u, 1u, 4u}) {
    const hal::TimeNs t = 1'000'000'000LL * (shot + 1);
    b.push_edge(edge(t));
  }
  const auto w = drain(b);
  CHECK(w[2].edge.seq == 2);
}

TEST_CASE("glitch edges do not shift the readout pairing") {
  TriggerConfig tc;
  tc.min_cycle_ns = 200'000'000;
  Encoder enc(kIds);
  EventAssembler a(kIds, tc);
  a.push_edge(edge(1'000'000'000));
  a.push_edge(edge(1'000'100'000));  // ringing
  a.push_frame(readout_frame(enc, 0), 1'050'000'000, hal::TimeSource::Kernel);
  a.push_edge(edge(2'000'000'000));
  a.push_frame(readout_frame(enc, 1), 2'050'000'000, hal::TimeSource::Kernel);
  const auto v = drain(a);
  REQUIRE(v.size() == 5);
  CHECK(v[1].verdict == EdgeVerdict::Glitch);
  CHECK(v[2].event.readout.seq == 0);
  CHECK(v[3].edge.seq == 1);
  CHECK(v[4].event.readout.seq == 1);
}

TEST_CASE("assembler capacity: refuses when full, counts, recovers") {
  EventAssembler a(kIds);
  CanFrame f{};
  f.id = 0x555;
  f.dlc = 8;
  for (std::size_t i = 0; i < EventAssembler::kCapacity; ++i) {
    REQUIRE(a.push_frame(f, static_cast<hal::TimeNs>(EventAssembler::kCapacity - i) * 1000, hal::TimeSource::Kernel));
  }
  CHECK_FALSE(a.push_frame(f, 0, hal::TimeSource::Kernel));
  CHECK_FALSE(a.push_edge(edge(0)));
  CHECK(a.overflows() == 2);
  const auto v = drain(a);
  REQUIRE(v.size() == EventAssembler::kCapacity);
  for (std::size_t i = 1; i < v.size(); ++i) CHECK(v[i - 1].t <= v[i].t);
  CHECK(a.push_frame(f, 0, hal::TimeSource::Kernel));
}

TEST_CASE("health records pass through untouched") {
  EventAssembler a(kIds);
  const AssembledItem it = a.process_edge(health_record(5, 0x0003, 0));
  CHECK_FALSE(it.has_event);
  CHECK(it.edge.type == EdgeType::Health);
  CHECK(it.edge.seq == 3);
  CHECK(a.trigger_counters().edges == 0);
}
