// The navigation frames and the navigation reset command: round trip,
// boundaries (saturation, negative values, not available, counter wrap),
// the reassembler, and every refusal of the command with its count.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/nav_codec.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;

namespace {

FrameIds nav_ids(bool enabled = true) {
  FrameIds ids;
  ids.nav_reset_enabled = enabled;
  return ids;
}

NavReadback round_trip(NavEncoder& enc, const FrameIds& ids, const NavState& s) {
  CanFrame f[kNavFrames];
  enc.encode(s, f);
  NavReadback back;
  REQUIRE(decode_navigation(f, ids, back));
  return back;
}

Reject send(Decoder& dec, const CanFrame& f) {
  hal::InputEvent ev[kMaxFrameEvents];
  int n = -1;
  const Reject r = dec.decode(f, 1000, hal::TimeSource::Kernel, 0, ev, n);
  CHECK(n == 0);  // a command is never an engine event
  return r;
}

}  // namespace

TEST_CASE("navigation set round trip within half an LSB") {
  const FrameIds ids = nav_ids();
  NavEncoder enc(ids);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uv(-800.0, 800.0), up(-2e5, 2e5), usv(0.0, 6.5), usp(0.0, 650.0);
  for (int i = 0; i < 3000; ++i) {
    NavState s;
    s.velocity = uv(rng);
    s.position = up(rng);
    s.velocity_sigma = usv(rng);
    s.position_sigma = usp(rng);
    s.seq = static_cast<std::uint32_t>(rng());
    s.resets = rng();
    const NavReadback b = round_trip(enc, ids, s);
    CHECK(std::fabs(b.state.velocity - s.velocity) <= 0.5e-4 * (1 + 1e-9));
    CHECK(std::fabs(b.state.position - s.position) <= 0.5e-4 * (1 + 1e-9));
    CHECK(std::fabs(b.state.velocity_sigma - s.velocity_sigma) <= 0.5e-4 * (1 + 1e-9));
    CHECK(std::fabs(b.state.position_sigma - s.position_sigma) <= 0.5e-2 * (1 + 1e-9));
    CHECK(b.state.seq == (s.seq & 0xFFFFu));
    CHECK(b.state.resets == (s.resets & 0xFFu));
    CHECK(b.counter == static_cast<std::uint8_t>(i & 0x3F));  // 6-bit counter, wraps 63 -> 0
    CHECK(b.flags == 0);
  }
  CHECK(enc.saturations().total() == 0);
}

TEST_CASE("navigation values saturate with their flag and are counted") {
  const FrameIds ids = nav_ids();
  NavEncoder enc(ids);
  NavState s;
  s.velocity = -1e4;        // beyond -838.8607
  s.position = 3e5;         // beyond 214748.3647
  s.velocity_sigma = 7.0;   // beyond 6.5535
  s.position_sigma = 1e3;   // beyond 655.35
  NavReadback b = round_trip(enc, ids, s);
  CHECK(b.state.velocity == -8388607e-4);
  CHECK(b.state.position == 2147483647e-4);
  CHECK(b.state.velocity_sigma == 6.5535);
  CHECK(b.state.position_sigma == 655.35);
  CHECK(b.flags == nav_flags::kMask);
  CHECK(enc.saturations().velocity == 1);
  CHECK(enc.saturations().position == 1);
  CHECK(enc.saturations().velocity_sigma == 1);
  CHECK(enc.saturations().position_sigma == 1);
  // Exactly the largest code is in range: no flag, no count.
  s.velocity = 838.8607;
  s.position = -214748.3647;
  s.velocity_sigma = 6.5535;
  s.position_sigma = 655.35;
  b = round_trip(enc, ids, s);
  CHECK(b.state.velocity == 8388607e-4);
  CHECK(b.state.position == -2147483647e-4);
  CHECK(b.flags == 0);
  CHECK(enc.saturations().total() == 4);
  // Not available / not known: NaN state -> n/a codes, sigma at the top with its flag (not a saturation).
  s.velocity = std::numeric_limits<double>::quiet_NaN();
  s.position = std::numeric_limits<double>::quiet_NaN();
  s.velocity_sigma = std::numeric_limits<double>::quiet_NaN();
  s.position_sigma = -1.0;
  b = round_trip(enc, ids, s);
  CHECK(std::isnan(b.state.velocity));
  CHECK(std::isnan(b.state.position));
  CHECK(b.state.velocity_sigma == 6.5535);
  CHECK(b.state.position_sigma == 655.35);
  CHECK(b.flags == (nav_flags::kVelocitySigmaSaturated | nav_flags::kPositionSigmaSaturated));
  CHECK(enc.saturations().total() == 4);
}

TEST_CASE("navigation set readback refuses broken sets") {
  const FrameIds ids = nav_ids();
  NavEncoder enc(ids);
  NavState s;
  s.velocity = 1.25;
  CanFrame f[kNavFrames];
  enc.encode(s, f);
  NavReadback b;
  REQUIRE(decode_navigation(f, ids, b));
  CanFrame bad[kNavFrames] = {f[0], f[1], f[2]};
  bad[1].data[3] ^= 0x01;  // CRC
  CHECK_FALSE(decode_navigation(bad, ids, b));
  CanFrame swapped[kNavFrames] = {f[1], f[0], f[2]};
  CHECK_FALSE(decode_navigation(swapped, ids, b));
  CanFrame other[kNavFrames];
  enc.encode(s, other);  // the next set: another counter
  CanFrame mixed[kNavFrames] = {f[0], other[1], f[2]};
  CHECK_FALSE(decode_navigation(mixed, ids, b));
  // The assembler: a complete set after a broken one.
  NavAssembler as(ids);
  CHECK_FALSE(as.push(f[0], b));
  CHECK_FALSE(as.push(f[2], b));  // m1 missing
  CHECK(as.broken_sets() == 1);
  CHECK_FALSE(as.push(other[0], b));
  CHECK_FALSE(as.push(other[1], b));
  REQUIRE(as.push(other[2], b));
  CHECK(b.state.velocity == 1.25);
  CHECK(b.counter == 1);
}

TEST_CASE("navigation reset command: accepted with a valid CRC and an advancing counter") {
  const FrameIds ids = nav_ids();
  Decoder dec(ids);
  CHECK(send(dec, nav_reset_command(ids, 250)) == Reject::None);  // the first: any counter
  CHECK(dec.nav_reset());
  CHECK(send(dec, nav_reset_command(ids, 250)) == Reject::BadCounter);  // a repeat
  CHECK_FALSE(dec.nav_reset());
  CHECK(send(dec, nav_reset_command(ids, 200)) == Reject::BadCounter);  // an old frame replayed
  CHECK(send(dec, nav_reset_command(ids, 4)) == Reject::None);          // 250 -> 4 wraps: d = 10
  CHECK(send(dec, nav_reset_command(ids, 4 + 127)) == Reject::None);    // d = 127: the largest step
  CHECK(send(dec, nav_reset_command(ids, 3)) == Reject::BadCounter);    // d = 128: behind
  CanFrame f = nav_reset_command(ids, 200);
  f.data[1] ^= 0x40;  // 136: would advance, but the CRC no longer matches
  CHECK(send(dec, f) == Reject::BadCrc);
  f = nav_reset_command(ids, 140);
  f.dlc = 7;
  CHECK(send(dec, f) == Reject::WrongDlc);
  f = nav_reset_command(ids, 140);
  f.flags = kCanFdFdf;
  CHECK(send(dec, f) == Reject::WrongDlc);
  f = nav_reset_command(ids, 140);
  f.data[0] = 2;  // unknown command
  f.data[7] = frame_crc(f.id, f.data);
  CHECK(send(dec, f) == Reject::OutOfRange);
  f = nav_reset_command(ids, 140);
  f.data[5] = 1;  // reserved byte
  f.data[7] = frame_crc(f.id, f.data);
  CHECK(send(dec, f) == Reject::OutOfRange);
  // Refusals changed no state: 140 still advances from 131.
  CHECK(send(dec, nav_reset_command(ids, 140)) == Reject::None);
  const DecodeCounters& c = dec.counters();
  CHECK(c.nav_reset_accepted == 4);
  CHECK(c.nav_reset_refused[static_cast<int>(Reject::BadCounter)] == 3);
  CHECK(c.nav_reset_refused[static_cast<int>(Reject::BadCrc)] == 1);
  CHECK(c.nav_reset_refused[static_cast<int>(Reject::WrongDlc)] == 2);
  CHECK(c.nav_reset_refused[static_cast<int>(Reject::OutOfRange)] == 2);
  CHECK(c.rejected[static_cast<int>(Reject::BadCounter)] == 3);  // also in the decoder's totals
  CHECK(c.nav_reset_disabled == 0);
}

TEST_CASE("navigation reset command is an unknown id when disabled") {
  const FrameIds ids = nav_ids(false);
  Decoder dec(ids);
  CHECK(send(dec, nav_reset_command(ids, 1)) == Reject::UnknownId);
  CHECK_FALSE(dec.nav_reset());
  CHECK(dec.counters().nav_reset_disabled == 1);
  CHECK(dec.counters().nav_reset_accepted == 0);
  CHECK(dec.counters().rejected[static_cast<int>(Reject::UnknownId)] == 1);
}

TEST_CASE("navigation rate as whole samples per set") {
  CHECK(nav_every(200.0, 10.0) == 20);
  CHECK(nav_every(200.0, 200.0) == 1);
  CHECK(nav_every(4000.0, 10.0) == 400);
  CHECK(nav_every(200.0, 0.0) == 0);   // off
  CHECK(nav_every(200.0, 30.0) == 0);  // 6.67 samples: refused
  CHECK(nav_every(200.0, 400.0) == 0); // faster than the samples
}
