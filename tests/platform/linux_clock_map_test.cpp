#include <catch2/catch.hpp>

#include "qfusion/linux/clock_map.hpp"

using namespace qfusion::linux_backend;

TEST_CASE("clock_map: bracketed pairs, smallest gap wins") {
  const ClockPair p = best_clock_pair(32);
  CHECK(p.gap() >= 0);
  CHECK(p.gap() < 1'000'000);  // < 1 ms even on a loaded machine
  const Ns direct = real_now() - mono_now();
  CHECK(std::llabs(p.offset() - direct) < 5'000'000);
}

TEST_CASE("clock_map: maps a realtime stamp onto monotonic") {
  ClockMapper m;
  m.init();
  const ClockPair p = read_clock_pair();
  Ns out = 0;
  // A stamp taken "now" maps to about now (within the pair's gap).
  REQUIRE(m.map(p.real, p.mono_after + 1000, out));
  CHECK(std::llabs(out - p.mono_before) < 2'000'000);
  // A stamp from 10 ms ago maps 10 ms back.
  REQUIRE(m.map(p.real - 10'000'000, p.mono_after, out));
  CHECK(std::llabs(out - (p.mono_before - 10'000'000)) < 2'000'000);
}

TEST_CASE("clock_map: small changes are slew-limited, steps are followed at once") {
  ClockMapConfig cfg;
  cfg.max_slew = 1000;
  cfg.step_threshold = 1'000'000;
  ClockMapper m(cfg);
  ClockPair p{100, 1'000'100, 100};  // offset 1'000'000
  m.init_from(p);
  CHECK(m.offset() == 1'000'000);
  // +5 us of "noise": moves only max_slew per update.
  m.update_from(ClockPair{200, 1'005'200, 200});
  CHECK(m.offset() == 1'001'000);
  m.update_from(ClockPair{300, 1'005'300, 300});
  CHECK(m.offset() == 1'002'000);
  // Within max_slew: taken as is.
  m.update_from(ClockPair{400, 1'002'900, 400});
  CHECK(m.offset() == 1'002'500);
  CHECK(m.stats().steps == 0);
  // A 1 s NTP step: followed at once and counted.
  m.update_from(ClockPair{500, 1'001'002'500 + 500, 500});
  CHECK(m.offset() == 1'001'002'500);
  CHECK(m.stats().steps == 1);
}

TEST_CASE("clock_map: stamps in the future or too old are refused and ask for a re-estimate") {
  ClockMapConfig cfg;
  cfg.max_future = 1'000'000;
  cfg.max_age = 2'000'000'000;
  ClockMapper m(cfg);
  m.init_from(ClockPair{0, 1'000'000'000'000, 0});  // offset 1e12
  Ns out = 0;
  const Ns mono_read = 50'000'000'000;
  // Mapped = stamp - 1e12.
  CHECK(m.map(1'000'000'000'000 + mono_read - 1000, mono_read, out));
  CHECK(out == mono_read - 1000);
  CHECK_FALSE(m.update_requested());
  // 5 ms in the future (the clock was stepped forward since the estimate).
  CHECK_FALSE(m.map(1'000'000'000'000 + mono_read + 5'000'000, mono_read, out));
  CHECK(out == mono_read);
  CHECK(m.update_requested());
  CHECK(m.stats().refused == 1);
  m.update_from(ClockPair{0, 1'000'000'000'000, 0});
  CHECK_FALSE(m.update_requested());
  // 3 s old: refused.
  CHECK_FALSE(m.map(1'000'000'000'000 + mono_read - 3'000'000'000, mono_read, out));
  // Within max_future: clamped to the read-back time.
  CHECK(m.map(1'000'000'000'000 + mono_read + 500'000, mono_read, out));
  CHECK(out == mono_read);
}
