// CAN codec, the classical batch frame (CAN FD): the byte layout against a
// hand-built frame, the FD lengths, round trips of 1..11 samples with their
// stamps, every reject rule, and the counter carried across frames.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>

#include "can_codec_fixtures.hpp"
#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
using namespace qfusion::protocol::codec_test;
namespace hal = qfusion::hal;

namespace {

constexpr hal::TimeNs kRx = 10'000'000'000;  // receive time of every frame here
constexpr std::int64_t kPeriod = 250'000;     // 4 kHz

// n samples with consecutive counters from seq0 and distinct values.
void batch(hal::ClassicalSample (&s)[kMaxBatchSamples], int n, std::uint32_t seq0) {
  for (int i = 0; i < n; ++i) s[i] = classical(0.5 * i - 1.25 + 1e-6 * (i + 1), seq0 + static_cast<std::uint32_t>(i));
}

CanFrame encode(Encoder& enc, int n, std::uint32_t seq0, std::uint32_t age_us = 100) {
  hal::ClassicalSample s[kMaxBatchSamples];
  batch(s, n, seq0);
  CanFrame f;
  REQUIRE(enc.classical_batch(s, n, age_us, f));
  return f;
}

Reject decode_n(Decoder& d, const CanFrame& f, hal::InputEvent (&ev)[kMaxFrameEvents], int& n) {
  return d.decode(f, kRx, hal::TimeSource::Kernel, 0, ev, n);
}

void reseal_fd(CanFrame& f) { f.data[f.dlc - 1] = frame_crc(f.id, f.data, f.dlc - 1u); }

}  // namespace

TEST_CASE("FD lengths and the batch frame length") {
  const int valid[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  int k = 0;
  for (int len = 0; len <= 70; ++len) {
    const bool expect = k < 16 && valid[k] == len;
    if (expect) ++k;
    CHECK(is_fd_length(static_cast<std::size_t>(len)) == expect);
  }
  CHECK(fd_length_at_least(9) == 12);
  CHECK(fd_length_at_least(25) == 32);
  CHECK(fd_length_at_least(47) == 48);
  CHECK(fd_length_at_least(49) == 64);
  CHECK(fd_length_at_least(65) == 0);
  // 7 + 5n rounded up: n = 1 -> 12 ... n = 8 -> 47 -> 48, n = 11 -> 62 -> 64.
  const int expect_len[] = {0, 12, 20, 24, 32, 32, 48, 48, 48, 64, 64, 64, 0};
  for (int n = 0; n <= 12; ++n) CHECK(batch_frame_length(n) == expect_len[n]);
  CHECK(batch_frame_length(-1) == 0);
}

TEST_CASE("batch frame layout matches a hand-built frame") {
  Encoder enc(kIds);
  hal::ClassicalSample s[kMaxBatchSamples];
  s[0] = classical(1.5, 0x1234);
  s[1] = classical(-2.000001, 0x1235, hal::classical_status::kOverTemp);
  s[2] = classical(std::numeric_limits<double>::quiet_NaN(), 0x1236);
  CanFrame f;
  REQUIRE(enc.classical_batch(s, 3, 0x2345, f));
  std::uint8_t want[24] = {0x34, 0x12, 3, 0, 0x45, 0x23,
                           // 1.5 m/s^2 = 1'500'000 = 0x0016E360
                           0x60, 0xE3, 0x16, 0x00, 0,
                           // -2'000'001 = 0xFFE17B7F
                           0x7F, 0x7B, 0xE1, 0xFF, hal::classical_status::kOverTemp,
                           // not available
                           0x00, 0x00, 0x00, 0x80, 0, 0, 0, 0};
  std::uint8_t crcbuf[4 + 23] = {0x01, 0x01, 0x00, 0x00};  // id 0x101, little-endian
  for (int i = 0; i < 23; ++i) crcbuf[4 + i] = want[i];
  want[23] = crc8(crcbuf, sizeof crcbuf);
  CHECK(f.id == 0x101);
  CHECK(f.dlc == 24);
  CHECK(f.flags == (kCanFdFdf | kCanFdBrs));
  for (int i = 0; i < 24; ++i) {
    INFO("byte " << i);
    CHECK(f.data[i] == want[i]);
  }
  for (int i = 24; i < kCanFdMaxLen; ++i) CHECK(f.data[i] == 0);
  // The age saturates at 65535 us; n outside 1..11 is refused.
  REQUIRE(enc.classical_batch(s, 1, 70000, f));
  CHECK(f.data[4] == 0xFF);
  CHECK(f.data[5] == 0xFF);
  CanFrame untouched{};
  CHECK_FALSE(enc.classical_batch(s, 0, 0, untouched));
  CHECK_FALSE(enc.classical_batch(s, 12, 0, untouched));
  CHECK(untouched.dlc == 0);
}

TEST_CASE("batch round trip of 1 to 11 samples with their stamps") {
  Encoder enc(kIds);
  Decoder dec(kIds, kPeriod);
  std::uint32_t seq = 65530;  // runs through the 16-bit wrap
  for (int n = 1; n <= kMaxBatchSamples; ++n) {
    hal::ClassicalSample s[kMaxBatchSamples];
    batch(s, n, seq);
    CanFrame f;
    REQUIRE(enc.classical_batch(s, n, 321, f));
    CHECK(f.dlc == batch_frame_length(n));
    hal::InputEvent ev[kMaxFrameEvents];
    int got = -1;
    REQUIRE(decode_n(dec, f, ev, got) == Reject::None);
    REQUIRE(got == n);
    for (int i = 0; i < n; ++i) {
      INFO("n " << n << " sample " << i);
      CHECK(ev[i].kind == hal::InputEvent::Kind::Classical);
      CHECK(ev[i].classical.accel == std::round(s[i].accel * 1e6) / 1e6);
      CHECK(ev[i].classical.seq == seq + static_cast<std::uint32_t>(i));
      CHECK(ev[i].classical.t == kRx - 321'000 - (n - 1 - i) * kPeriod);
      CHECK(ev[i].classical.time_source == hal::TimeSource::Kernel);
    }
    seq += static_cast<std::uint32_t>(n);
  }
  CHECK(dec.counters().batch_frames == 11);
  CHECK(dec.counters().batch_samples == 66);
  CHECK(dec.counters().accepted == 11);
  CHECK(dec.counters().classical_gaps == 0);
  CHECK(dec.counters().rejected_total() == 0);
}

TEST_CASE("batch saturation, status and not-available per sample") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::ClassicalSample s[3] = {classical(2500.0, 7), classical(std::nan(""), 8),
                               classical(-1.0, 9, hal::classical_status::kSelfTestFail)};
  CanFrame f;
  REQUIRE(enc.classical_batch(s, 3, 0, f));
  hal::InputEvent ev[kMaxFrameEvents];
  int n = 0;
  REQUIRE(decode_n(dec, f, ev, n) == Reject::None);
  REQUIRE(n == 3);
  CHECK(ev[0].classical.accel == 2000.0);
  CHECK(ev[0].classical.status == hal::classical_status::kSaturated);
  CHECK(std::isnan(ev[1].classical.accel));
  CHECK(ev[2].classical.status == hal::classical_status::kSelfTestFail);
  CHECK(dec.counters().not_available == 1);
  // The one-event form returns the first sample.
  Decoder dec1(kIds);
  hal::InputEvent one;
  REQUIRE(dec1.decode(f, kRx, hal::TimeSource::Kernel, 0, one) == Reject::None);
  CHECK(one.classical.seq == 7);
}

TEST_CASE("batch rejects: format, length, CRC, reserved bits, count, range") {
  Encoder enc(kIds);
  const CanFrame good = encode(enc, 8, 100);
  REQUIRE(good.dlc == 48);
  auto reject_of = [&](const CanFrame& f) {
    Decoder dec(kIds);
    hal::InputEvent ev[kMaxFrameEvents];
    ev[0].classical.seq = 0xDEAD;
    int n = -1;
    const Reject r = decode_n(dec, f, ev, n);
    if (r != Reject::None) {
      CHECK(n == 0);
      CHECK(ev[0].classical.seq == 0xDEAD);  // untouched
      CHECK(dec.counters().rejected[static_cast<int>(r)] == 1);
    }
    return r;
  };
  CHECK(reject_of(good) == Reject::None);
  SECTION("a classic frame on the batch id") {
    CanFrame f = good;
    f.flags = 0;
    CHECK(reject_of(f) == Reject::WrongDlc);
  }
  SECTION("BRS and ESI do not matter") {
    CanFrame f = good;
    f.flags = kCanFdFdf | kCanFdEsi;
    CHECK(reject_of(f) == Reject::None);
  }
  SECTION("length not the smallest FD length for n") {
    CanFrame f = good;
    f.dlc = 64;
    reseal_fd(f);
    CHECK(reject_of(f) == Reject::WrongDlc);
    f = good;
    f.dlc = 32;
    reseal_fd(f);
    CHECK(reject_of(f) == Reject::WrongDlc);
    f = good;
    f.data[2] = 5;  // 5 samples need 32 bytes
    reseal_fd(f);
    CHECK(reject_of(f) == Reject::WrongDlc);
  }
  SECTION("lengths that are no FD length or too short to hold a batch") {
    for (int len : {0, 7, 8, 9, 47, 49, 65, 255}) {
      CanFrame f = good;
      f.dlc = static_cast<std::uint8_t>(len);
      INFO("len " << len);
      CHECK(reject_of(f) == Reject::WrongDlc);
    }
  }
  SECTION("bad CRC, wrong id") {
    CanFrame f = good;
    f.data[47] ^= 0x01;
    CHECK(reject_of(f) == Reject::BadCrc);
    f = good;
    f.data[10] ^= 0x40;
    CHECK(reject_of(f) == Reject::BadCrc);
    f = good;
    FrameIds other = kIds;
    other.classical_batch = 0x102;
    f.id = 0x102;
    Decoder dec(other);
    hal::InputEvent ev[kMaxFrameEvents];
    int n = 0;
    CHECK(decode_n(dec, f, ev, n) == Reject::BadCrc);
  }
  SECTION("reserved bits and padding") {
    for (int byte : {2, 3, 46}) {
      CanFrame f = good;
      f.data[byte] |= 0x10;
      reseal_fd(f);
      INFO("byte " << byte);
      CHECK(reject_of(f) == Reject::OutOfRange);
    }
  }
  SECTION("count 0 and above 11") {
    for (int n : {0, 12, 15}) {
      CanFrame f = good;
      f.data[2] = static_cast<std::uint8_t>(n);
      reseal_fd(f);
      CHECK(reject_of(f) == Reject::OutOfRange);
    }
  }
  SECTION("a record out of range or with a reserved status bit rejects the frame") {
    CanFrame f = good;
    const std::uint32_t big = 2'000'000'001u;
    std::uint8_t* r = f.data + kBatchHeaderBytes + kBatchRecordBytes * 7;
    r[0] = static_cast<std::uint8_t>(big);
    r[1] = static_cast<std::uint8_t>(big >> 8);
    r[2] = static_cast<std::uint8_t>(big >> 16);
    r[3] = static_cast<std::uint8_t>(big >> 24);
    reseal_fd(f);
    CHECK(reject_of(f) == Reject::OutOfRange);
    f = good;
    f.data[kBatchHeaderBytes + kBatchRecordBytes * 3 + 4] = 0x08;
    reseal_fd(f);
    CHECK(reject_of(f) == Reject::OutOfRange);
  }
  SECTION("an FD frame on the classical or a readout id") {
    CanFrame f = enc.classical(classical(1.0, 1));
    f.flags = kCanFdFdf;
    CHECK(reject_of(f) == Reject::WrongDlc);
    // fuzz_can_codec finding: the readout decoder took an 8-byte FD frame.
    for (std::uint8_t ch = 0; ch < 2; ++ch) {
      f = enc.readout(readout(0.25, 5000, 3, ch));
      f.flags = kCanFdFdf | kCanFdBrs;
      CHECK(reject_of(f) == Reject::WrongDlc);
    }
  }
}

TEST_CASE("batch counter runs across batch and classical frames") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::InputEvent ev[kMaxFrameEvents];
  int n = 0;
  REQUIRE(decode_n(dec, encode(enc, 8, 0), ev, n) == Reject::None);
  REQUIRE(decode_n(dec, encode(enc, 8, 8), ev, n) == Reject::None);
  CHECK(ev[0].classical.seq == 8);
  // A classical frame continues the same counter.
  hal::InputEvent one;
  REQUIRE(dec.decode(enc.classical(classical(0.0, 16)), kRx, hal::TimeSource::Kernel, 0, one) == Reject::None);
  CHECK(one.classical.seq == 16);
  // A lost frame: 8 samples missing.
  REQUIRE(decode_n(dec, encode(enc, 8, 25), ev, n) == Reject::None);
  CHECK(dec.counters().classical_gaps == 8);
  CHECK(ev[7].classical.seq == 32);
  // The same frame again, a frame ending on the last counter, one starting
  // on it: repeats (they contain the last accepted counter).
  CHECK(decode_n(dec, encode(enc, 8, 25), ev, n) == Reject::BadCounter);
  CHECK(decode_n(dec, encode(enc, 3, 30), ev, n) == Reject::BadCounter);
  CHECK(decode_n(dec, encode(enc, 3, 32), ev, n) == Reject::BadCounter);
  // Behind the last one: stale.
  CHECK(decode_n(dec, encode(enc, 4, 20), ev, n) == Reject::BadCounter);
  CHECK(dec.counters().rejected[static_cast<int>(Reject::BadCounter)] == 4);
  // Continuing: accepted, no new gap.
  REQUIRE(decode_n(dec, encode(enc, 2, 33), ev, n) == Reject::None);
  CHECK(dec.counters().classical_gaps == 8);
  CHECK(dec.counters().classical_resyncs == 0);
  // A frame repeated many times stays a repeat: it never counts towards the
  // stale-run resync (which would jump the seq by almost 2^16).
  const CanFrame last = encode(enc, 8, 35);
  REQUIRE(decode_n(dec, last, ev, n) == Reject::None);
  for (int k = 0; k < 3 * Decoder::kResyncAfter; ++k) CHECK(decode_n(dec, last, ev, n) == Reject::BadCounter);
  CHECK(dec.counters().classical_resyncs == 0);
  REQUIRE(decode_n(dec, encode(enc, 8, 43), ev, n) == Reject::None);
  CHECK(ev[0].classical.seq == 43);
}

TEST_CASE("batch counter resync after a sensor restart") {
  Encoder enc(kIds);
  Decoder dec(kIds);
  hal::InputEvent ev[kMaxFrameEvents];
  int n = 0;
  REQUIRE(decode_n(dec, encode(enc, 8, 40000), ev, n) == Reject::None);
  // The sensor restarts 30000 counts behind: stale until kResyncAfter frames.
  std::uint32_t c = 40007u - 30000u;
  for (int i = 0; i < Decoder::kResyncAfter; ++i) {
    CHECK(decode_n(dec, encode(enc, 8, c), ev, n) == Reject::BadCounter);
    c += 8;
  }
  REQUIRE(decode_n(dec, encode(enc, 8, c), ev, n) == Reject::None);
  CHECK(dec.counters().classical_resyncs == 1);
  const std::uint32_t first = ev[0].classical.seq;
  CHECK(ev[7].classical.seq == first + 7);
  REQUIRE(decode_n(dec, encode(enc, 8, c + 8), ev, n) == Reject::None);
  CHECK(ev[0].classical.seq == first + 8);
}

TEST_CASE("batch stamps saturate on hostile receive times and the period is bounded") {
  Encoder enc(kIds);
  Decoder dec(kIds, -5);
  CHECK(dec.classical_period_ns() == kDefaultClassicalPeriodNs);
  CHECK(Decoder(kIds, std::numeric_limits<std::int64_t>::max()).classical_period_ns() == 1'000'000'000);
  hal::InputEvent ev[kMaxFrameEvents];
  int n = 0;
  const hal::TimeNs lo = std::numeric_limits<hal::TimeNs>::min();
  REQUIRE(dec.decode(encode(enc, 11, 0, 65535), lo + 10, hal::TimeSource::Kernel, 0, ev, n) == Reject::None);
  REQUIRE(n == 11);
  for (int i = 0; i < n; ++i) CHECK(ev[i].classical.t == lo);
}
