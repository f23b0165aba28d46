// ClassicalChecks: one case per test (finite, range, spike, step, stuck) and
// the conditions under which the jump test stands aside.
#include <catch2/catch.hpp>

#include <limits>
#include <vector>

#include "qfusion/core/classical_checks.hpp"

using namespace qfusion::core;
namespace hal = qfusion::hal;

namespace {

constexpr hal::TimeNs kPeriod = 5'000'000;  // 200 Hz

// Runs the checks as the engine does: check, then settle with the engine's
// validity (clean and step readings are usable; a held spike keeps the
// reference) and the value it keeps (the previous one for a held reading).
struct Driver {
  ClassicalChecks checks;
  bool have_previous = false;
  double kept = 0.0;
  hal::TimeNs t = 0;
  std::uint32_t seq = 0;

  explicit Driver(const ClassicalConfig& c) : checks(c) {}
  ClassicalVerdict feed(double accel, std::uint8_t status = 0, hal::TimeNs dt = kPeriod, std::uint32_t dseq = 1) {
    t += dt;
    seq += dseq;
    hal::ClassicalSample s;
    s.t = t;
    s.seq = seq;
    s.accel = accel;
    s.status = status;
    const ClassicalVerdict v = checks.check(s, have_previous, kept);
    const bool held = v == ClassicalVerdict::NonFinite || v == ClassicalVerdict::OutOfRange ||
                      v == ClassicalVerdict::Spike;
    const bool valid = (v == ClassicalVerdict::Clean || v == ClassicalVerdict::Step) &&
                       !(status & hal::classical_status::kSaturated);
    checks.settle(s, valid, v == ClassicalVerdict::Spike);
    if (!held) kept = accel;
    have_previous = true;
    return v;
  }
};

ClassicalConfig jump_config() {
  ClassicalConfig c;
  c.max_jump = 0.5;
  return c;
}

}  // namespace

TEST_CASE("classical finite test: NaN and inf are NonFinite, anything finite passes", "[classical_checks]") {
  CHECK_FALSE(ClassicalChecks::finite(std::numeric_limits<double>::quiet_NaN()));
  CHECK_FALSE(ClassicalChecks::finite(std::numeric_limits<double>::infinity()));
  CHECK_FALSE(ClassicalChecks::finite(-std::numeric_limits<double>::infinity()));
  CHECK(ClassicalChecks::finite(1e308));
  Driver d{ClassicalConfig{}};
  CHECK(d.feed(std::numeric_limits<double>::quiet_NaN()) == ClassicalVerdict::NonFinite);
  CHECK(d.feed(1.0) == ClassicalVerdict::Clean);
}

TEST_CASE("classical range test: above classical.range is OutOfRange, the range itself passes", "[classical_checks]") {
  ClassicalConfig c;
  c.range = 100.0;
  const ClassicalChecks checks(c);
  CHECK(checks.in_range(100.0));
  CHECK(checks.in_range(-100.0));
  CHECK_FALSE(checks.in_range(100.00000000000001));
  CHECK_FALSE(checks.in_range(-150.0));
  Driver d{c};
  CHECK(d.feed(-100.5) == ClassicalVerdict::OutOfRange);
  CHECK(d.feed(99.0) == ClassicalVerdict::Clean);
}

TEST_CASE("classical spike test: a short excursion beyond max_jump is a spike, the level is kept", "[classical_checks]") {
  Driver d{jump_config()};
  for (int i = 0; i < 3; ++i) REQUIRE(d.feed(1.0) == ClassicalVerdict::Clean);
  CHECK(d.feed(1.49) == ClassicalVerdict::Clean);  // within max_jump of the last clean one
  CHECK(d.feed(3.0) == ClassicalVerdict::Spike);
  CHECK(d.feed(3.1) == ClassicalVerdict::Spike);   // still away from the kept 1.49
  CHECK(d.feed(1.5) == ClassicalVerdict::Clean);   // back: the spike is over
  CHECK(d.feed(-1.0) == ClassicalVerdict::Spike);  // the other way too
}

TEST_CASE("classical step test: a new level that persists kStepConfirm samples is a step", "[classical_checks]") {
  Driver d{jump_config()};
  for (int i = 0; i < 3; ++i) REQUIRE(d.feed(1.0) == ClassicalVerdict::Clean);
  for (int i = 1; i < ClassicalChecks::kStepConfirm; ++i) {
    INFO("sample " << i << " at the new level");
    CHECK(d.feed(2.0 + 0.01 * i) == ClassicalVerdict::Spike);
  }
  CHECK(d.feed(2.05) == ClassicalVerdict::Step);
  CHECK(d.feed(2.06) == ClassicalVerdict::Clean);  // the new level is the reference now
  // A wandering excursion (each sample far from the one before) never
  // confirms, as long as the jump test spans it (kStepConfirm + 2 samples).
  for (int i = 0; i < ClassicalChecks::kStepConfirm + 2; ++i) {
    CHECK(d.feed(i % 2 == 0 ? 4.0 : 5.0) == ClassicalVerdict::Spike);
  }
}

TEST_CASE("classical stuck test: stuck_samples identical readings in a row are Stuck until it changes", "[classical_checks]") {
  ClassicalConfig c;
  c.stuck_samples = 4;
  Driver d{c};
  CHECK(d.feed(0.25) == ClassicalVerdict::Clean);
  CHECK(d.feed(0.25) == ClassicalVerdict::Clean);
  CHECK(d.feed(0.25) == ClassicalVerdict::Clean);
  CHECK(d.feed(0.25) == ClassicalVerdict::Stuck);  // the 4th identical reading
  CHECK(d.feed(0.25) == ClassicalVerdict::Stuck);
  CHECK(d.feed(0.2500000000000001) == ClassicalVerdict::Clean);
  c.stuck_samples = 0;  // off
  Driver off{c};
  for (int i = 0; i < 50; ++i) CHECK(off.feed(0.25) == ClassicalVerdict::Clean);
}

TEST_CASE("classical jump test stands aside after a gap, a clipped reading or with max_jump 0", "[classical_checks]") {
  SECTION("a time gap longer than kStepConfirm + 2 periods") {
    Driver d{jump_config()};
    d.feed(1.0);
    CHECK(d.feed(3.0, 0, (ClassicalChecks::kStepConfirm + 3) * kPeriod) == ClassicalVerdict::Clean);
  }
  SECTION("a counter gap longer than kStepConfirm + 2 samples") {
    Driver d{jump_config()};
    d.feed(1.0);
    CHECK(d.feed(3.0, 0, kPeriod, ClassicalChecks::kStepConfirm + 3) == ClassicalVerdict::Clean);
  }
  SECTION("after a saturated reading (not a clean reference)") {
    Driver d{jump_config()};
    d.feed(1.0);
    CHECK(d.feed(1.0, hal::classical_status::kSaturated) == ClassicalVerdict::Clean);
    CHECK(d.feed(3.0) == ClassicalVerdict::Clean);
  }
  SECTION("max_jump 0 is off") {
    Driver d{ClassicalConfig{}};
    d.feed(1.0);
    CHECK(d.feed(1000.0) == ClassicalVerdict::Clean);
  }
}
