// CAN codec: CRC known answers, round trips over the full ranges, the
// resolutions (1 um/s^2, 2^-22), every rejection reason, counter unwrapping,
// gaps and repeats, the readout seq rule, output readback.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;
namespace core = qfusion::core;

namespace {

const FrameIds kIds{};

hal::ClassicalSample classical(double a, std::uint32_t seq, std::uint8_t status = 0) {
  hal::ClassicalSample s;
  s.t = 1000;
  s.accel = a;
  s.seq = seq;
  s.status = status;
  return s;
}

hal::ShotReadout readout(double signal, double atoms, std::uint32_t seq, std::uint8_t ch = 0) {
  hal::ShotReadout r;
  r.t_rx = 2000;
  r.seq = seq;
  r.channel = ch;
  r.signal = signal;
  r.atoms = atoms;
  return r;
}

Reject decode1(Decoder& d, const CanFrame& f, hal::InputEvent& ev, std::uint32_t latest = 0) {
  return d.decode(f, 5000, hal::TimeSource::Kernel, latest, ev);
}

void reseal(CanFrame& f) { f.data[7] = frame_crc(f.id, f.data); }

}  // namespace

TEST_CASE("CRC-8 SAE J1850 known answers") {
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  CHECK(crc8(check, 9, 0xFF) == 0x4B);  // the catalogue check value of CRC-8/SAE-J1850
  const std::uint8_t zeros[4] = {0, 0, 0, 0};
  CHECK(crc8(zeros, 4, 0xFF) == 0x59);
  const std::uint8_t one[1] = {0x00};
  CHECK(crc8(one, 1, 0xFF) == 0x3B);
  CHECK(crc8(nullptr, 0, 0xFF) == 0x00);  // empty: init ^ xor-out
  // Chaining: crc(a || b) == crc8(b, crc8(a) ^ 0xFF).
  CHECK(crc8(check + 4, 5, static_cast<std::uint8_t>(crc8(check, 4, 0xFF) ^ 0xFF)) == 0x4B);
  // The frame CRC covers the id (little-endian) then bytes 0..6: the worked
  // example of docs/can-protocol.md.
  const std::uint8_t data[8] = {0x40, 0x42, 0x0F, 0x00, 0x2A, 0x00, 0x00, 0x00};
  const std::uint8_t buf[11] = {0x00, 0x01, 0x00, 0x00, 0x40, 0x42, 0x0F, 0x00, 0x2A, 0x00, 0x00};
  CHECK(frame_crc(0x100, data) == crc8(buf, 11, 0xFF));
  CHECK(frame_crc(0x100, data) == 0x5E);
  CHECK(frame_crc(0x101, data) != frame_crc(0x100, data));
}

TEST_CASE("to_string names every reason") {
  CHECK(std::string(to_string(Reject::None)) == "none");
  CHECK(std::string(to_string(Reject::UnknownId)) == "unknown_id");
  CHECK(std::string(to_string(Reject::WrongDlc)) == "wrong_dlc");
  CHECK(std::string(to_string(Reject::BadCrc)) == "bad_crc");
  CHECK(std::string(to_string(Reject::OutOfRange)) == "out_of_range");
  CHECK(std::string(to_string(Reject::BadCounter)) == "bad_counter");
  CHECK(std::string(to_string(Reject::kCount)) == "invalid");
}

TEST_CASE("classical frame layout and worked example") {
  Encoder enc(kIds);
  const CanFrame f = enc.classical(classical(1.0, 42));
  CHECK(f.id == 0x100);
  CHECK(f.dlc == 8);
  const std::uint8_t expect[8] = {0x40, 0x42, 0x0F, 0x00, 0x2A, 0x00, 0x00, 0x5E};
  CHECK(std::memcmp(f.data, expect, 8) == 0);
}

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

TEST_CASE("every rejection reason") {
  Encoder enc(kIds);
  hal::InputEvent ev;
  ev.kind = hal::InputEvent::Kind::Trigger;
  ev.trigger.seq = 777;
  const CanFrame good_c = enc.classical(classical(1.0, 1));
  const CanFrame good_r = enc.readout(readout(0.25, 5000, 3, 0));

  SECTION("unknown id, RTR, error frames, 29-bit variant of a known id") {
    Decoder dec(kIds);
    CanFrame f = good_c;
    for (std::uint32_t id : {0x0u, 0x101u, 0x200u, 0x210u, 0x100u | kCanEffFlag, 0x100u | kCanRtrFlag,
                             0x100u | kCanErrFlag, 0x7FFu}) {
      f.id = id;
      reseal(f);
      CHECK(decode1(dec, f, ev) == Reject::UnknownId);
    }
    CHECK(dec.counters().rejected[static_cast<int>(Reject::UnknownId)] == 8);
    CHECK(ev.trigger.seq == 777);  // untouched
  }
  SECTION("wrong DLC") {
    Decoder dec(kIds);
    for (int dlc : {0, 1, 7, 9, 15}) {
      CanFrame f = good_c;
      f.dlc = static_cast<std::uint8_t>(dlc);
      CHECK(decode1(dec, f, ev) == Reject::WrongDlc);
      CanFrame g = good_r;
      g.dlc = static_cast<std::uint8_t>(dlc);
      CHECK(decode1(dec, g, ev) == Reject::WrongDlc);
    }
  }
  SECTION("bad CRC: every single-bit error, and a misrouted frame") {
    Decoder dec(kIds);
    for (int byte = 0; byte < 8; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        CanFrame f = good_c;
        f.data[byte] = static_cast<std::uint8_t>(f.data[byte] ^ (1u << bit));
        CHECK(decode1(dec, f, ev) == Reject::BadCrc);
        CanFrame g = good_r;
        g.data[byte] = static_cast<std::uint8_t>(g.data[byte] ^ (1u << bit));
        CHECK(decode1(dec, g, ev) == Reject::BadCrc);
      }
    }
    // A readout payload sent on the other channel's id fails: the id is in the CRC.
    CanFrame m = good_r;
    m.id = kIds.readout[1];
    CHECK(decode1(dec, m, ev) == Reject::BadCrc);
    CHECK(dec.counters().rejected[static_cast<int>(Reject::BadCrc)] == 129);
    CHECK(dec.counters().accepted == 0);
  }
  SECTION("out of range") {
    Decoder dec(kIds);
    CanFrame f = good_c;
    const std::uint32_t raw = 2'000'000'001u;  // 2000.000001 m/s^2
    f.data[0] = static_cast<std::uint8_t>(raw & 0xFF);
    f.data[1] = static_cast<std::uint8_t>((raw >> 8) & 0xFF);
    f.data[2] = static_cast<std::uint8_t>((raw >> 16) & 0xFF);
    f.data[3] = static_cast<std::uint8_t>((raw >> 24) & 0xFF);
    reseal(f);
    CHECK(decode1(dec, f, ev) == Reject::OutOfRange);
    const std::int32_t neg = -2'000'000'001;
    const auto u = static_cast<std::uint32_t>(neg);
    for (int i = 0; i < 4; ++i) f.data[i] = static_cast<std::uint8_t>((u >> (8 * i)) & 0xFF);
    reseal(f);
    CHECK(decode1(dec, f, ev) == Reject::OutOfRange);
    // Reserved classical status bit.
    CanFrame s = good_c;
    s.data[6] = 0x08;
    reseal(s);
    CHECK(decode1(dec, s, ev) == Reject::OutOfRange);
    // Readout: channel byte does not match the id, or reserved bits set.
    CanFrame r = good_r;
    r.data[6] = 1;
    reseal(r);
    CHECK(decode1(dec, r, ev) == Reject::OutOfRange);
    r.data[6] = 0x04;
    reseal(r);
    CHECK(decode1(dec, r, ev) == Reject::OutOfRange);
    CHECK(dec.counters().rejected[static_cast<int>(Reject::OutOfRange)] == 5);
    // The counter state is untouched by rejected frames: the next good one is the first.
    REQUIRE(decode1(dec, good_c, ev) == Reject::None);
    CHECK(dec.counters().classical_gaps == 0);
  }
  SECTION("bad counter") {
    Decoder dec(kIds);
    REQUIRE(decode1(dec, good_c, ev) == Reject::None);
    CHECK(decode1(dec, good_c, ev) == Reject::BadCounter);
  }
}

TEST_CASE("extended ids") {
  FrameIds ids;
  ids.classical = 0x18FF0001u | kCanEffFlag;
  ids.readout[0] = 0x18FF0010u | kCanEffFlag;
  ids.readout[1] = 0x18FF0011u | kCanEffFlag;
  Encoder enc(ids);
  Decoder dec(ids);
  hal::InputEvent ev;
  const CanFrame f = enc.classical(classical(1.5, 9));
  CHECK(f.id == ids.classical);
  REQUIRE(decode1(dec, f, ev) == Reject::None);
  CHECK(ev.classical.accel == 1.5);
  CanFrame g = f;
  g.id = 0x18FF0001u;  // same number, 11/29-bit flag missing
  CHECK(decode1(dec, g, ev) == Reject::UnknownId);
}

TEST_CASE("fused frame round trip") {
  Encoder enc(kIds);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2100.0, 2100.0);
  std::uniform_real_distribution<double> us(0.0, 4e-3);
  for (int i = 0; i < 5000; ++i) {
    hal::FusedOutput o;
    o.accel = u(rng);
    o.accel_sigma = us(rng);
    o.flags = static_cast<std::uint16_t>(i & 0xFF);
    o.seq = static_cast<std::uint32_t>(i);
    o.bias = 1.0;  // not on the wire
    const CanFrame f = enc.fused(o);
    CHECK(f.id == kIds.fused);
    hal::FusedOutput back;
    REQUIRE(decode_fused(f, kIds, back));
    CHECK(back.accel == std::round(o.accel * 1e6) / 1e6);
    CHECK(std::fabs(back.accel_sigma - o.accel_sigma) <= 0.5e-6 + 1e-15);
    CHECK(back.flags == o.flags);
    CHECK(back.seq == static_cast<std::uint32_t>(i & 0xF));  // the rolling 4-bit counter
    CHECK(back.bias == 0.0);
  }
  hal::FusedOutput o;
  o.accel = 1e6;
  o.accel_sigma = 1.0;
  hal::FusedOutput back;
  REQUIRE(decode_fused(enc.fused(o), kIds, back));
  CHECK(back.accel == 2147.483647);
  CHECK(back.accel_sigma == 4095e-6);
  o.accel = std::nan("");
  o.accel_sigma = std::nan("");
  REQUIRE(decode_fused(enc.fused(o), kIds, back));
  CHECK(std::isnan(back.accel));
  CHECK(back.accel_sigma == 4095e-6);
  o.accel = 1.0;
  o.flags = 0xFFFF;  // only the defined bits 0-7 go out
  REQUIRE(decode_fused(enc.fused(o), kIds, back));
  CHECK(back.flags == 0xFF);
  CanFrame bad = enc.fused(o);
  bad.data[2] ^= 1;
  CHECK_FALSE(decode_fused(bad, kIds, back));
  CanFrame wrong = enc.fused(o);
  wrong.id = 0x201;
  CHECK_FALSE(decode_fused(wrong, kIds, back));
}

TEST_CASE("status set round trip and reassembly") {
  Encoder enc(kIds);
  StatusAssembler sa(kIds);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ub(-2.0, 2.0);
  std::uniform_real_distribution<double> us(-0.08, 0.08);
  std::uniform_real_distribution<double> usig(0.0, 0.0167);
  std::uniform_int_distribution<std::int32_t> un(-8388607, 8388607);
  for (int i = 0; i < 3000; ++i) {
    hal::ShotStatus st;
    st.seq = static_cast<std::uint32_t>(i);
    st.decision = static_cast<hal::ShotDecision>(i % static_cast<int>(hal::ShotDecision::kCount));
    st.branch = static_cast<std::int8_t>((i % 3) - 1);
    st.channel_mask = static_cast<std::uint8_t>(i & 3);
    st.fringe = un(rng);
    st.p_wrong = std::pow(10.0, -static_cast<double>(i % 60));
    st.margin = static_cast<double>(i % 250) * 0.5;
    st.bias = ub(rng);
    st.bias_sigma = usig(rng);
    st.scale_factor = us(rng);
    core::EngineCounters c;
    c.classical_held_nonfinite = 1;
    c.classical_held_range = 2;
    c.classical_dropped_time = 3;
    c.classical_seq_gaps = static_cast<std::uint64_t>(i);
    c.classical_time_gaps = 65536;  // mod 2^16
    c.trigger_glitches = 250;
    c.triggers_dropped_time = 10;   // 260 mod 256 = 4
    c.readouts_no_trigger = 1;
    c.readouts_late = 2;
    c.shots[0] = 100;
    c.shots[1] = 7;
    c.shots[9] = 5;
    const auto health = static_cast<std::uint16_t>(i * 37);
    CanFrame frames[Encoder::kStatusFrames];
    REQUIRE(enc.status(st, c, health, frames) == Encoder::kStatusFrames);
    StatusReadback back;
    REQUIRE(decode_status(frames, kIds, back));
    CHECK(back.counter == (i & 63));
    CHECK(back.decision == st.decision);
    CHECK(back.branch == st.branch);
    CHECK(back.channel_mask == st.channel_mask);
    CHECK(back.fringe == st.fringe);
    CHECK(back.margin == st.margin);
    CHECK(std::fabs(back.bias - st.bias) <= 0.5e-9 + 1e-15);
    CHECK(std::fabs(back.bias_sigma - st.bias_sigma) <= 0.5e-9 + 1e-15);
    CHECK(std::fabs(back.scale_factor - st.scale_factor) <= 0.5e-8 + 1e-15);
    const double nl = static_cast<double>(i % 60);
    CHECK(std::fabs(-std::log10(back.p_wrong) - nl) <= 0.125 + 1e-9);
    CHECK(back.health_flags == health);
    CHECK(back.classical_faults == static_cast<std::uint16_t>(6 + i));
    CHECK(back.shots_rejected == 12);
    CHECK(back.trigger_faults == 4);
    CHECK(back.readout_faults == 3);
    // The same frames through the stream reassembler.
    StatusReadback sb;
    for (int k = 0; k < 3; ++k) CHECK_FALSE(sa.push(frames[k], sb));
    REQUIRE(sa.push(frames[3], sb));
    CHECK(sb.fringe == back.fringe);
  }
  CHECK(sa.broken_sets() == 0);
}

TEST_CASE("status saturation and special values") {
  Encoder enc(kIds);
  hal::ShotStatus st;
  st.fringe = 100'000'000;
  st.p_wrong = 0.0;
  st.margin = 1e9;
  st.bias = 100.0;
  st.bias_sigma = 1.0;
  st.scale_factor = 1.0;
  core::EngineCounters c;
  CanFrame frames[Encoder::kStatusFrames];
  enc.status(st, c, 0, frames);
  StatusReadback b;
  REQUIRE(decode_status(frames, kIds, b));
  CHECK(b.fringe == 8388607);
  CHECK(b.p_wrong == 0.0);   // code 255
  CHECK(b.margin == 127.5);
  CHECK(b.bias == 2.147483647);
  CHECK(b.bias_sigma == 0.016777215);
  CHECK(b.scale_factor == 0.08388607);
  st.fringe = -100'000'000;
  st.p_wrong = std::nan("");
  st.margin = std::nan("");
  st.bias = std::nan("");
  st.bias_sigma = std::nan("");
  st.scale_factor = std::nan("");
  enc.status(st, c, 0, frames);
  REQUIRE(decode_status(frames, kIds, b));
  CHECK(b.fringe == -8388607);
  CHECK(b.p_wrong == 1.0);   // code 0: unknown counts as worst
  CHECK(b.margin == 0.0);
  CHECK(std::isnan(b.bias));
  CHECK(b.bias_sigma == 0.016777215);
  CHECK(std::isnan(b.scale_factor));
  st.p_wrong = 1e-100;  // below 10^-63.75: saturates at 254 or 255? -> 255 is "zero"
  enc.status(st, c, 0, frames);
  REQUIRE(decode_status(frames, kIds, b));
  CHECK(frames[0].data[5] == 255);
}

TEST_CASE("status reassembly drops broken sets") {
  Encoder enc(kIds);
  StatusAssembler sa(kIds);
  hal::ShotStatus st;
  core::EngineCounters c;
  CanFrame a[4], b[4];
  enc.status(st, c, 1, a);
  enc.status(st, c, 2, b);
  StatusReadback out;
  // m0 m1 of set a, then set b complete: a is broken.
  CHECK_FALSE(sa.push(a[0], out));
  CHECK_FALSE(sa.push(a[1], out));
  for (int i = 0; i < 3; ++i) CHECK_FALSE(sa.push(b[i], out));
  REQUIRE(sa.push(b[3], out));
  CHECK(out.health_flags == 2);
  CHECK(sa.broken_sets() == 1);
  // Mixed counters: m0..m1 of a, m2..m3 of b.
  CHECK_FALSE(sa.push(a[0], out));
  CHECK_FALSE(sa.push(a[1], out));
  CHECK_FALSE(sa.push(b[2], out));
  CHECK_FALSE(sa.push(b[3], out));
  CHECK(sa.broken_sets() == 3);
  // A corrupted frame.
  CanFrame bad = a[1];
  bad.data[3] ^= 0x10;
  CHECK_FALSE(sa.push(a[0], out));
  CHECK_FALSE(sa.push(bad, out));
  CHECK(sa.broken_sets() == 4);
  // decode_status refuses out-of-order sets.
  CanFrame swapped[4] = {a[1], a[0], a[2], a[3]};
  CHECK_FALSE(decode_status(swapped, kIds, out));
}
