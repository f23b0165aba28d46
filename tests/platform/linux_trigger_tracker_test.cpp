#include <catch2/catch.hpp>

#include "qfusion/linux/trigger_tracker.hpp"

using namespace qfusion::linux_backend;

namespace {
constexpr std::int64_t kS = 1'000'000'000;
}

TEST_CASE("trigger tracker: regular edges are numbered 0, 1, 2...") {
  TriggerTracker t;
  std::uint32_t seq = 99;
  for (std::uint32_t i = 0; i < 5; ++i) {
    CHECK(t.on_edge(static_cast<std::int64_t>(i) * kS + 1000 * i, seq) == EdgeVerdict::Trigger);
    CHECK(seq == i);
  }
  CHECK(t.counters().accepted == 5);
  CHECK(t.counters().glitches == 0);
  CHECK(t.counters().missing == 0);
}

TEST_CASE("trigger tracker: a double trigger is a glitch and takes no seq") {
  TriggerTracker t;
  std::uint32_t seq = 0;
  t.on_edge(0, seq);
  CHECK(t.on_edge(3'000'000, seq) == EdgeVerdict::Glitch);  // 3 ms later
  CHECK(seq == 0);
  CHECK(t.on_edge(kS, seq) == EdgeVerdict::Trigger);
  CHECK(seq == 1);
  CHECK(t.counters().glitches == 1);
  CHECK(t.counters().edges == 3);
}

TEST_CASE("trigger tracker: missed edges advance the seq by the missed cycles") {
  TriggerTracker t;
  std::uint32_t seq = 0;
  t.on_edge(0, seq);
  t.on_edge(kS, seq);
  CHECK(seq == 1);
  // Edge of cycle 2 lost: next edge at 3 s is cycle 3.
  CHECK(t.on_edge(3 * kS, seq) == EdgeVerdict::Trigger);
  CHECK(seq == 3);
  CHECK(t.counters().missing == 1);
  // 1.4 cycles: jitter, not a miss.
  t.on_edge(3 * kS + 1'400'000'000, seq);
  CHECK(seq == 4);
  CHECK(t.counters().missing == 1);
  // Three cycles lost.
  t.on_edge(3 * kS + 1'400'000'000 + 4 * kS, seq);
  CHECK(seq == 8);
  CHECK(t.counters().missing == 4);
  CHECK(t.counters().gap_events == 2);
}

TEST_CASE("trigger tracker: time going backwards is refused") {
  TriggerTracker t;
  std::uint32_t seq = 0;
  t.on_edge(5 * kS, seq);
  CHECK(t.on_edge(4 * kS, seq) == EdgeVerdict::Backwards);
  CHECK(seq == 0);
  CHECK(t.counters().backwards == 1);
  CHECK(t.last_seq() == 0);
}
