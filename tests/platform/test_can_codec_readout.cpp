// CAN codec, readout frames: round trip over the full range at 2^-22, the
// atom number, the readout seq rule, repeats, stale frames and gaps per channel.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>

#include "can_codec_fixtures.hpp"
#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
using namespace qfusion::protocol::codec_test;
namespace hal = qfusion::hal;

TEST_CASE("readout round trip over the full range at 2^-22") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  const double lsb = std::ldexp(1.0, -22);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-2.0 + lsb, 2.0 - lsb);
  std::uint32_t seq = 0;
  auto check_one = [&](double s, double atoms, std::uint8_t ch) {
    const CanFrame f = enc.readout(readout(s, atoms, seq, ch));
    CHECK(f.id == kIds.readout[ch]);
    hal::InputEvent ev;
    REQUIRE(dec.decode(f, 7000, hal::TimeSource::Kernel, seq, ev) == Reject::None);
    REQUIRE(ev.kind == hal::InputEvent::Kind::Readout);
    CHECK(ev.readout.signal == std::round(s / lsb) * lsb);
    CHECK(std::fabs(ev.readout.signal - s) <= 0.5 * lsb);
    CHECK(ev.readout.channel == ch);
    CHECK(ev.readout.seq == seq);
    CHECK(ev.readout.t_rx == 7000);
    ++seq;
    return ev.readout.atoms;
  };
  for (int i = 0; i < 20000; ++i) check_one(u(rng), 10000.0, static_cast<std::uint8_t>(i & 1));
  // Extremes and exact LSB multiples (>= 20-bit resolution over +-2: 22 bits of fraction).
  check_one(2.0 - lsb, 1.0, 0);
  check_one(-(2.0 - lsb), 1.0, 0);
  check_one(lsb, 1.0, 0);
  check_one(-lsb, 1.0, 0);
  check_one(0.0, 1.0, 0);
  CHECK(check_one(0.5, 65535.0, 0) == 65535.0);
  CHECK(check_one(0.5, 1e9, 0) == 65535.0);   // saturating
  CHECK(check_one(0.5, 0.0, 0) == 0.0);       // not reported
  CHECK(check_one(0.5, -5.0, 0) == 0.0);      // not representable: not reported
  CHECK(check_one(0.5, 1234.4, 0) == 1234.0);
  CHECK(check_one(0.5, 1234.5, 0) == 1235.0);
  // Saturation of the signal.
  hal::InputEvent ev;
  REQUIRE(dec.decode(enc.readout(readout(5.0, 1, seq, 0)), 0, hal::TimeSource::Kernel, seq, ev) == Reject::None);
  CHECK(ev.readout.signal == 2.0 - lsb);
  ++seq;
  REQUIRE(dec.decode(enc.readout(readout(-5.0, 1, seq, 0)), 0, hal::TimeSource::Kernel, seq, ev) == Reject::None);
  CHECK(ev.readout.signal == -(2.0 - lsb));
  ++seq;
  REQUIRE(dec.decode(enc.readout(readout(std::nan(""), 1, seq, 0)), 0, hal::TimeSource::Kernel, seq, ev) ==
          Reject::None);
  CHECK(std::isnan(ev.readout.signal));
}

TEST_CASE("readout seq: nearest trigger seq with the same low byte") {
  Encoder enc(kIds);
  struct Case {
    std::uint32_t latest, counter_of, expect;
  } cases[] = {
      {300, 300, 300}, {300, 299, 299}, {300, 301, 301}, {300, 173, 173},
      {300, 172, 172},  // k == 128: the earlier one
      {300, 171, 427},  // 129 back or 127 forward: forward
      {0, 200, 200},    // never below 0
      {5, 250, 250},    // 250 would be 5 - 11 < 0 -> forward
      {0xFFFFFFF0u, 0x05, 0xFFFFFF05u},
  };
  for (const Case& c : cases) {
    Decoder dec(kIds);
    hal::InputEvent ev;
    const CanFrame f = enc.readout(readout(0.1, 100, c.counter_of, 0));
    REQUIRE(dec.decode(f, 0, hal::TimeSource::Kernel, c.latest, ev) == Reject::None);
    INFO("latest " << c.latest << " counter " << (c.counter_of & 0xFF));
    CHECK(ev.readout.seq == c.expect);
  }
}

TEST_CASE("readout repeats, stale and gaps per channel") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::InputEvent ev;
  REQUIRE(dec.decode(enc.readout(readout(0.1, 1, 10, 0)), 0, hal::TimeSource::Kernel, 10, ev) == Reject::None);
  REQUIRE(dec.decode(enc.readout(readout(0.1, 1, 10, 1)), 0, hal::TimeSource::Kernel, 10, ev) == Reject::None);
  CHECK(dec.decode(enc.readout(readout(0.1, 1, 10, 0)), 0, hal::TimeSource::Kernel, 10, ev) == Reject::BadCounter);
  REQUIRE(dec.decode(enc.readout(readout(0.1, 1, 13, 0)), 0, hal::TimeSource::Kernel, 13, ev) == Reject::None);
  CHECK(dec.counters().readout_gaps == 2);
  CHECK(dec.decode(enc.readout(readout(0.1, 1, 12, 0)), 0, hal::TimeSource::Kernel, 13, ev) == Reject::BadCounter);
  REQUIRE(dec.decode(enc.readout(readout(0.1, 1, 11, 1)), 0, hal::TimeSource::Kernel, 13, ev) == Reject::None);
  CHECK(dec.counters().readout_gaps == 2);
  CHECK(dec.counters().rejected[static_cast<int>(Reject::BadCounter)] == 2);
}
