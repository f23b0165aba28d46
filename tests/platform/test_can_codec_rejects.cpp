// CAN codec rejections: every reason by name, every reason produced, and
// extended (29-bit) ids.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>

#include "can_codec_fixtures.hpp"
#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
using namespace qfusion::protocol::codec_test;
namespace hal = qfusion::hal;

TEST_CASE("to_string names every reason") {
  CHECK(std::string(to_string(Reject::None)) == "none");
  CHECK(std::string(to_string(Reject::UnknownId)) == "unknown_id");
  CHECK(std::string(to_string(Reject::WrongDlc)) == "wrong_dlc");
  CHECK(std::string(to_string(Reject::BadCrc)) == "bad_crc");
  CHECK(std::string(to_string(Reject::OutOfRange)) == "out_of_range");
  CHECK(std::string(to_string(Reject::BadCounter)) == "bad_counter");
  CHECK(std::string(to_string(Reject::kCount)) == "invalid");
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
    for (std::uint32_t id : {0x0u, 0x102u, 0x200u, 0x210u, 0x100u | kCanEffFlag, 0x100u | kCanRtrFlag,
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
