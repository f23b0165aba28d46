// ShotMatcher: slots, pairing by shot number, every readout outcome (before
// and after its shot closed), the order shots close in, and the timeouts.
#include <catch2/catch.hpp>

#include "qfusion/core/limits.hpp"
#include "qfusion/core/shot_matcher.hpp"

using namespace qfusion::core;
namespace hal = qfusion::hal;

namespace {

constexpr hal::TimeNs kMs = 1'000'000;
constexpr hal::TimeNs kTwoT = 2 * kMs;
constexpr hal::TimeNs kLatency = 500 * kMs;
constexpr hal::TimeNs kTimeout = 400 * kMs;

hal::ShotTrigger trigger(std::uint32_t seq, hal::TimeNs t) {
  hal::ShotTrigger tr;
  tr.seq = seq;
  tr.t = t;
  return tr;
}

hal::ShotReadout readout(std::uint32_t seq, hal::TimeNs t_rx, int ch = 0) {
  hal::ShotReadout r;
  r.seq = seq;
  r.t_rx = t_rx;
  r.channel = static_cast<std::uint8_t>(ch);
  r.signal = 0.1 * (ch + 1);
  return r;
}

}  // namespace

TEST_CASE("shot matcher opens kMaxPending shots and refuses one more", "[shot_matcher]") {
  ShotMatcher m(1, kTwoT, kLatency, kTimeout);
  for (int i = 0; i < ShotMatcher::kMaxPending; ++i) {
    REQUIRE(m.open(trigger(static_cast<std::uint32_t>(i), i * 1000 * kMs)) != nullptr);
  }
  CHECK(m.pending_count() == ShotMatcher::kMaxPending);
  CHECK(m.open(trigger(99, 9000 * kMs)) == nullptr);
  m.close(*m.oldest(), false);
  CHECK(m.pending_count() == ShotMatcher::kMaxPending - 1);
  CHECK(m.open(trigger(99, 9000 * kMs)) != nullptr);
}

TEST_CASE("shot matcher pairs readouts by shot number, whatever the arrival order", "[shot_matcher]") {
  ShotMatcher m(2, kTwoT, kLatency, kTimeout);
  PendingShot* a = m.open(trigger(7, 1000 * kMs));
  PendingShot* b = m.open(trigger(8, 1200 * kMs));
  REQUIRE(a != nullptr);
  REQUIRE(b != nullptr);
  CHECK(m.add_readout(readout(8, 1260 * kMs, 1)) == ReadoutMatch::Matched);
  CHECK(m.add_readout(readout(7, 1261 * kMs, 0)) == ReadoutMatch::Matched);
  CHECK(b->readout_mask == 2u);
  CHECK(a->readout_mask == 1u);
  CHECK(a->readouts[0].signal == 0.1);
  CHECK(b->readouts[1].signal == 0.2);
}

TEST_CASE("shot matcher tells every readout outcome apart", "[shot_matcher]") {
  ShotMatcher m(1, kTwoT, kLatency, kTimeout);
  const hal::TimeNs t0 = 1000 * kMs;
  PendingShot* p = m.open(trigger(7, t0));
  REQUIRE(p != nullptr);
  CHECK(m.add_readout(readout(7, kMaxAbsTimeNs + 1)) == ReadoutMatch::BadTime);
  CHECK(m.add_readout(readout(7, t0 + 50 * kMs, 1)) == ReadoutMatch::BadChannel);
  CHECK(m.add_readout(readout(6, t0 + 50 * kMs)) == ReadoutMatch::NoTrigger);      // never triggered
  CHECK(m.add_readout(readout(7, t0 + kTwoT - 1)) == ReadoutMatch::NoTrigger);      // before the window ended
  CHECK(m.add_readout(readout(7, t0 + kLatency + 1)) == ReadoutMatch::Late);        // beyond max latency
  CHECK(m.add_readout(readout(7, t0 + kLatency)) == ReadoutMatch::Matched);         // the limit itself is in
  CHECK(m.add_readout(readout(7, t0 + kLatency)) == ReadoutMatch::Duplicate);       // same channel again
  CHECK(p->readout_mask == 1u);

  SECTION("after its shot was processed: a duplicate") {
    m.close(*p, false);
    CHECK(m.add_readout(readout(7, t0 + 60 * kMs)) == ReadoutMatch::Duplicate);
  }
  SECTION("after its shot timed out: late") {
    m.close(*p, true);
    CHECK(m.add_readout(readout(7, t0 + 60 * kMs)) == ReadoutMatch::Late);
  }
}

TEST_CASE("shot matcher remembers the last kClosedMemory closed shots only", "[shot_matcher]") {
  ShotMatcher m(1, kTwoT, kLatency, kTimeout);
  for (std::uint32_t seq = 0; seq <= ShotMatcher::kClosedMemory; ++seq) {
    PendingShot* p = m.open(trigger(seq, seq * 1000 * kMs));
    REQUIRE(p != nullptr);
    m.close(*p, true);
  }
  // Shot 0 is forgotten: its readout has no trigger; shot 1 is remembered.
  CHECK(m.add_readout(readout(0, 1000 * kMs)) == ReadoutMatch::NoTrigger);
  CHECK(m.add_readout(readout(1, 1100 * kMs)) == ReadoutMatch::Late);
}

TEST_CASE("shot matcher closes shots in trigger order, complete or timed out", "[shot_matcher]") {
  ShotMatcher m(2, kTwoT, kLatency, kTimeout);
  PendingShot* late = m.open(trigger(2, 2000 * kMs));
  PendingShot* early = m.open(trigger(1, 1000 * kMs));  // a later slot, an earlier trigger
  REQUIRE(late != nullptr);
  REQUIRE(early != nullptr);
  CHECK(m.oldest() == early);

  ClassicalRing ring;
  ring.push({1000 * kMs + kTwoT - 1, 0.0, true});
  REQUIRE(m.add_readout(readout(1, 1050 * kMs, 0)) == ReadoutMatch::Matched);
  CHECK_FALSE(m.complete(*early, ring));  // one channel of two
  REQUIRE(m.add_readout(readout(1, 1051 * kMs, 1)) == ReadoutMatch::Matched);
  CHECK_FALSE(m.complete(*early, ring));  // the samples do not cover the window yet
  ring.push({1000 * kMs + kTwoT, 0.0, true});
  CHECK(m.complete(*early, ring));

  CHECK_FALSE(m.timed_out(*late, 2000 * kMs + kTimeout));
  CHECK(m.timed_out(*late, 2000 * kMs + kTimeout + 1));
  m.close(*early, false);
  CHECK(m.oldest() == late);
  m.close(*late, true);
  CHECK(m.oldest() == nullptr);
  CHECK(m.pending_count() == 0);
}
