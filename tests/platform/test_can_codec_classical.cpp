// CAN codec, classical frames: round trip over the full range at 1 um/s^2,
// saturation, status bits and not-available, counter unwrapping, gaps,
// repeats, stale frames and resync.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "can_codec_fixtures.hpp"
#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
using namespace qfusion::protocol::codec_test;
namespace hal = qfusion::hal;

TEST_CASE("classical round trip over the full range at 1 um/s^2") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2000.0, 2000.0);
  std::uint32_t seq = 0;
  auto check_one = [&](double a) {
    const CanFrame f = enc.classical(classical(a, seq));
    hal::InputEvent ev;
    REQUIRE(decode1(dec, f, ev) == Reject::None);
    REQUIRE(ev.kind == hal::InputEvent::Kind::Classical);
    const double expect = std::round(a * 1e6) / 1e6;
    CHECK(ev.classical.accel == expect);
    CHECK(std::fabs(ev.classical.accel - a) <= 0.5e-6 + 1e-12);
    CHECK(ev.classical.seq == seq);
    CHECK(ev.classical.t == 5000);
    CHECK(ev.classical.time_source == hal::TimeSource::Kernel);
    CHECK(ev.classical.status == 0);
    ++seq;
  };
  for (int i = 0; i < 20000; ++i) check_one(u(rng));
  for (double a : {-2000.0, 2000.0, 0.0, 1e-6, -1e-6, 1999.999999, -1999.999999, 1.4e-6, 1.6e-6, 9.81}) check_one(a);
  // Resolution: consecutive LSBs are distinct values 1e-6 apart.
  for (std::int64_t k : {1, 2, 3, 1000, 123456789, -987654321}) {
    const double a = static_cast<double>(k) / 1e6;
    const CanFrame f = enc.classical(classical(a, seq));
    hal::InputEvent ev;
    REQUIRE(decode1(dec, f, ev) == Reject::None);
    CHECK(ev.classical.accel == a);
    ++seq;
  }
  CHECK(dec.counters().accepted == seq);
  CHECK(dec.counters().classical_gaps == 0);
}

TEST_CASE("classical saturation, status bits, not-available") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::InputEvent ev;
  REQUIRE(decode1(dec, enc.classical(classical(2500.0, 0)), ev) == Reject::None);
  CHECK(ev.classical.accel == 2000.0);
  CHECK(ev.classical.status == hal::classical_status::kSaturated);
  REQUIRE(decode1(dec, enc.classical(classical(-1e9, 1)), ev) == Reject::None);
  CHECK(ev.classical.accel == -2000.0);
  CHECK(ev.classical.status == hal::classical_status::kSaturated);
  const std::uint8_t all = hal::classical_status::kSaturated | hal::classical_status::kSelfTestFail |
                           hal::classical_status::kOverTemp;
  REQUIRE(decode1(dec, enc.classical(classical(3.0, 2, all)), ev) == Reject::None);
  CHECK(ev.classical.status == all);
  REQUIRE(decode1(dec, enc.classical(classical(3.0, 3, 0xF8)), ev) == Reject::None);  // undefined bits not sent
  CHECK(ev.classical.status == 0);
  std::uint32_t seq = 4;
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    const CanFrame f = enc.classical(classical(bad, seq++));
    hal::InputEvent e2;
    CHECK(f.data[0] == 0x00);
    CHECK(f.data[3] == 0x80);  // INT32_MIN: not available
    REQUIRE(decode1(dec, f, e2) == Reject::None);
    CHECK(std::isnan(e2.classical.accel));
  }
  CHECK(dec.counters().not_available == 3);
}

TEST_CASE("classical counter: unwrap, gaps, repeats, stale frames, resync") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::InputEvent ev;
  REQUIRE(decode1(dec, enc.classical(classical(0.0, 65534)), ev) == Reject::None);
  CHECK(ev.classical.seq == 65534);
  REQUIRE(decode1(dec, enc.classical(classical(0.0, 65535)), ev) == Reject::None);
  REQUIRE(decode1(dec, enc.classical(classical(0.0, 65536)), ev) == Reject::None);  // counter 0
  CHECK(ev.classical.seq == 65536);
  REQUIRE(decode1(dec, enc.classical(classical(0.0, 65540)), ev) == Reject::None);  // 3 missing
  CHECK(ev.classical.seq == 65540);
  CHECK(dec.counters().classical_gaps == 3);
  // Repeat.
  CHECK(decode1(dec, enc.classical(classical(0.0, 65540)), ev) == Reject::BadCounter);
  // Stale (behind).
  CHECK(decode1(dec, enc.classical(classical(0.0, 65539)), ev) == Reject::BadCounter);
  CHECK(dec.counters().rejected[static_cast<int>(Reject::BadCounter)] == 2);
  // The stream goes on.
  REQUIRE(decode1(dec, enc.classical(classical(0.0, 65541)), ev) == Reject::None);
  CHECK(ev.classical.seq == 65541);
  // A sensor restart (counter back to 0): kResyncAfter stale frames, then resync.
  for (int i = 0; i < Decoder::kResyncAfter; ++i) {
    CHECK(decode1(dec, enc.classical(classical(0.0, static_cast<std::uint32_t>(i))), ev) == Reject::BadCounter);
  }
  REQUIRE(decode1(dec, enc.classical(classical(0.0, Decoder::kResyncAfter)), ev) == Reject::None);
  CHECK(dec.counters().classical_resyncs == 1);
  const std::uint32_t s0 = ev.classical.seq;
  REQUIRE(decode1(dec, enc.classical(classical(0.0, Decoder::kResyncAfter + 1)), ev) == Reject::None);
  CHECK(ev.classical.seq == s0 + 1);  // monotonic 32-bit seq continues
  CHECK(dec.counters().frames == dec.counters().accepted + dec.counters().rejected_total());
}
