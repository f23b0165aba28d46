// The receive-side stamp filter of CAN FD batch frames (BatchStampFilter):
// delays that only ever add (bus waits, host stalls) are removed down to the
// least-delayed frame, the sample instants come out evenly spaced and
// increasing, a slower sensor clock is followed, a counter jump re-anchors,
// anything that is not a well-formed batch frame keeps its stamp.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <random>

#include "qfusion/linux/batch_stamps.hpp"

using namespace qfusion;
using linux_backend::BatchStampFilter;

namespace {

constexpr std::int64_t kPeriod = 250'000;  // 4 kHz
const protocol::FrameIds kIds{};

// The batch frame of samples first .. first + 7 with LastSampleAge age_us.
protocol::CanFrame batch(std::uint32_t first, std::uint32_t age_us) {
  hal::ClassicalSample s[8];
  for (int i = 0; i < 8; ++i) {
    s[i].seq = first + static_cast<std::uint32_t>(i);
    s[i].accel = 9.8;
  }
  protocol::Encoder enc(kIds);
  protocol::CanFrame f;
  REQUIRE(enc.classical_batch(s, 8, age_us, f));
  return f;
}

}  // namespace

TEST_CASE("batch stamps: added delays are removed, instants evenly spaced and increasing") {
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  std::mt19937_64 rng(20261217);
  std::uniform_int_distribution<std::int64_t> delay(0, 5'000'000);  // up to 5 ms, 20 x the period
  const std::int64_t t0 = 1'000'000'000;
  std::int64_t prev = 0, worst_late = 0, worst_spacing = 0;
  int early = 0;
  for (std::uint32_t k = 0; k < 2000; ++k) {
    const std::uint32_t first = 8 * k;
    const std::int64_t instant = t0 + static_cast<std::int64_t>(first + 7) * kPeriod;  // the last sample's
    const std::uint32_t age_us = 30;
    // Every 10th frame arrives without delay (the first one too).
    const std::int64_t d = (k % 10 == 0) ? 0 : delay(rng);
    const std::int64_t t = instant + age_us * 1000 + d;
    const std::int64_t out = flt.stamp(batch(first, age_us), t);
    const std::int64_t got = out - age_us * 1000;  // what the decoder takes as the last instant
    CHECK(out <= t);
    early += got < instant ? 1 : 0;
    worst_late = std::max(worst_late, got - instant);
    if (k > 0) worst_spacing = std::max(worst_spacing, std::abs(got - prev - 8 * kPeriod));
    prev = got;
  }
  // The leak, 200 ppm of the frame interval (2 ms: 400 ns per frame), is all
  // that is left of up to 5 ms of delay: at most 9 frames of it (3.6 us)
  // before the next undelayed frame resets it; never below the truth.
  CHECK(early == 0);
  CHECK(worst_late <= 3'600);
  CHECK(worst_spacing <= 3'600);
  CHECK(flt.max_shift_ns() >= 4'000'000);
  CHECK(flt.anchors() == 1);
  CHECK(flt.frames() == 2000);
  CHECK(flt.adjusted() >= 1790);  // every delayed frame (9 in 10, less the odd zero draw)
}

TEST_CASE("batch stamps: the instants are within the leak of the truth and strictly increasing") {
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::int64_t> delay(0, 3'000'000);
  std::int64_t prev_first = INT64_MIN;
  std::int64_t worst = 0;
  for (std::uint32_t k = 0; k < 5000; ++k) {
    const std::uint32_t first = 8 * k;
    const std::int64_t instant = 5'000'000'000 + static_cast<std::int64_t>(first + 7) * kPeriod;
    const std::int64_t d = (k % 25 == 0) ? 0 : delay(rng);
    const std::int64_t out = flt.stamp(batch(first, 100), instant + 100'000 + d) - 100'000;
    const std::int64_t first_instant = out - 7 * kPeriod;
    REQUIRE(first_instant > prev_first);  // no sample before the previous frame's
    prev_first = first_instant + 7 * kPeriod;
    worst = std::max(worst, out - instant);
    REQUIRE(out >= instant);
  }
  // Between undelayed frames (25 frames, 50 ms) the leak adds at most
  // 200 ppm x 50 ms = 10 us.
  CHECK(worst <= 10'000);
}

TEST_CASE("batch stamps: from a delayed first frame the timeline converges with increasing instants") {
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  std::int64_t prev_last = INT64_MIN, err = 0;
  for (std::uint32_t k = 0; k < 400; ++k) {
    const std::uint32_t first = 8 * k;
    const std::int64_t instant = 1'000'000'000 + static_cast<std::int64_t>(first + 7) * kPeriod;
    const std::int64_t d = k == 0 ? 30'000'000 : 0;  // the anchor frame 30 ms late, the rest on time
    const std::int64_t got = flt.stamp(batch(first, 0), instant + d);
    REQUIRE(got - 7 * kPeriod > prev_last);  // this frame's first sample after the last one's
    prev_last = got;
    err = got - instant;
  }
  // 125 us per frame: 30 ms gone after 240 frames.
  CHECK(err == 0);
}

TEST_CASE("batch stamps: a backlog read at once with falling ages keeps its order and increasing instants") {
  // A sender catching up: frames k = 0..49 written back to back, each with
  // the age its lateness gives (30 ms falling by 2.5 ms per frame), all
  // received within 1 ms. Raw t - age would run backwards in time order of
  // the stamps; the assembler orders by the stamp: it must increase.
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  std::int64_t prev_out = INT64_MIN, prev_last = INT64_MIN;
  for (std::uint32_t k = 0; k < 50; ++k) {
    const std::int64_t lag = 30'000 - 2'500 * static_cast<std::int64_t>(k);
    const auto age_us = static_cast<std::uint32_t>(lag > 0 ? lag : 0);
    const std::int64_t t = 2'000'000'000 + 20'000 * static_cast<std::int64_t>(k);
    const std::int64_t out = flt.stamp(batch(8 * k, age_us), t);
    const std::int64_t last = out - static_cast<std::int64_t>(age_us) * 1000;
    REQUIRE(out > prev_out);
    REQUIRE(last - 7 * kPeriod > prev_last);
    prev_out = out;
    prev_last = last;
  }
}

TEST_CASE("batch stamps: a slower sensor clock is followed by the leak") {
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  // The sensor's samples are 100 ppm further apart than the configured
  // period; every frame undelayed. o rises 100 ppm x 2 ms = 200 ns per frame,
  // the leak allows 400 ns: o_min follows with no lag.
  std::int64_t worst = 0;
  for (std::uint32_t k = 0; k < 3000; ++k) {
    const std::uint32_t first = 8 * k;
    const std::int64_t instant =
        1'000'000'000 + (static_cast<std::int64_t>(first + 7) * kPeriod * 1'000'100) / 1'000'000;
    const std::int64_t out = flt.stamp(batch(first, 10), instant + 10'000) - 10'000;
    worst = std::max(worst, instant - out);
  }
  CHECK(worst <= 1);  // integer rounding only
  CHECK(flt.anchors() == 1);
}

TEST_CASE("batch stamps: a counter jump or a far offset re-anchors, other frames keep their stamp") {
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  CHECK(flt.stamp(batch(0, 0), 1'000'000'000) == 1'000'000'000);
  // 3 ms late: back on the timeline (plus one frame's leak, 400 ns).
  CHECK(flt.stamp(batch(8, 0), 1'000'000'000 + 8 * kPeriod + 3'000'000) == 1'000'000'000 + 8 * kPeriod + 400);
  // The sensor restarted (counter back at 0): its stamp is taken as it is.
  CHECK(flt.stamp(batch(0, 0), 2'000'000'000) == 2'000'000'000);
  CHECK(flt.anchors() == 2);
  // 2 s later than the timeline says: re-anchored too.
  CHECK(flt.stamp(batch(8, 0), 4'000'000'000) == 4'000'000'000);
  CHECK(flt.anchors() == 3);
  // Not a batch frame: a classic frame, another id, a bad CRC.
  protocol::Encoder enc(kIds);
  hal::ClassicalSample s;
  s.seq = 5;
  const protocol::CanFrame classic = enc.classical(s);
  CHECK(flt.stamp(classic, 123) == 123);
  protocol::CanFrame other = batch(16, 0);
  other.id = 0x555;
  CHECK(flt.stamp(other, 456) == 456);
  protocol::CanFrame crc = batch(16, 0);
  crc.data[10] ^= 1;
  CHECK(flt.stamp(crc, 789) == 789);
  CHECK(flt.frames() == 4);
}

// The filter reports a verified CRC, and only for a good batch frame: the
// live loop then lets the decoder skip its own check. A frame it did not
// verify still has its CRC checked by the decoder.
TEST_CASE("batch stamps: crc_ok only for a verified batch frame, and the decoder still refuses a bad one") {
  BatchStampFilter flt(kIds.classical_batch, kPeriod);
  bool ok = false;
  const protocol::CanFrame good = batch(0, 30);
  flt.stamp(good, 1'000'000'000, ok);
  CHECK(ok);
  protocol::CanFrame bad = batch(8, 30);
  bad.data[6] ^= 0x01;  // an accel bit: the CRC no longer matches
  flt.stamp(bad, 1'002'000'000, ok);
  CHECK_FALSE(ok);
  protocol::CanFrame classic{};
  classic.id = kIds.classical;
  classic.dlc = 8;
  flt.stamp(classic, 1'003'000'000, ok);
  CHECK_FALSE(ok);

  protocol::Decoder dec(kIds, kPeriod);
  hal::InputEvent ev[protocol::kMaxFrameEvents];
  int n = 0;
  CHECK(dec.decode(bad, 1'002'000'000, hal::TimeSource::Kernel, 0, ev, n, false) == protocol::Reject::BadCrc);
  CHECK(dec.decode(good, 1'000'000'000, hal::TimeSource::Kernel, 0, ev, n, true) == protocol::Reject::None);
  CHECK(n == 8);
}
