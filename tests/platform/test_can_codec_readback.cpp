// CAN codec output readback: the fused frame and the status set round trip,
// saturation and special values, and the status reassembler.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>

#include "can_codec_fixtures.hpp"
#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
using namespace qfusion::protocol::codec_test;
namespace hal = qfusion::hal;
namespace core = qfusion::core;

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
