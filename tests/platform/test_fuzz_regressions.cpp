// Regression tests for what the fuzz_can_codec target found (docs/fuzzing.md).
// The inputs are also replayed by the fuzz preset from
// tests/fuzz/regressions/fuzz_can_codec/.
#include <catch2/catch.hpp>

#include <cstdint>

#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;
namespace core = qfusion::core;

namespace {

const FrameIds kIds{};

// A sealed status set m0..m3 (counter 0) with the given m0 payload bytes 1-6.
void status_set(CanFrame frames[Encoder::kStatusFrames], const std::uint8_t m0[6]) {
  for (int i = 0; i < Encoder::kStatusFrames; ++i) {
    frames[i] = CanFrame{};
    frames[i].id = kIds.status;
    frames[i].dlc = 8;
    frames[i].data[0] = static_cast<std::uint8_t>(i);
    if (i == 0) {
      for (int k = 0; k < 6; ++k) frames[i].data[1 + k] = m0[k];
    }
    frames[i].data[7] = frame_crc(frames[i].id, frames[i].data);
  }
}

}  // namespace

// Finding 2: decode_status accepted m0 codes the encoder never sends (fringe
// -2^23, decision 10..15, branch code 2), so encode(decode(x)) != x.
TEST_CASE("fuzz regression: decode_status refuses m0 codes outside their ranges", "[protocol][fuzz]") {
  CanFrame frames[Encoder::kStatusFrames];
  StatusReadback out;

  const std::uint8_t fringe_min[6] = {0x00, 0x00, 0x80, 0, 0, 0};  // -8388608
  status_set(frames, fringe_min);
  CHECK_FALSE(decode_status(frames, kIds, out));

  for (std::uint8_t d = static_cast<std::uint8_t>(hal::ShotDecision::kCount); d < 16; ++d) {
    const std::uint8_t decision[6] = {0, 0, 0, d, 0, 0};
    status_set(frames, decision);
    CHECK_FALSE(decode_status(frames, kIds, out));
  }

  const std::uint8_t branch2[6] = {0, 0, 0, 0x20, 0, 0};
  status_set(frames, branch2);
  CHECK_FALSE(decode_status(frames, kIds, out));
}

TEST_CASE("fuzz regression: status sets at the ends of the m0 ranges round-trip exactly", "[protocol][fuzz]") {
  // Fringe +-8388607 (the saturation bounds), the last decision, branch -1.
  for (const std::int32_t n : {8388607, -8388607}) {
    hal::ShotStatus st;
    st.fringe = n;
    st.decision = hal::ShotDecision::MissingReadout;
    st.branch = -1;
    st.channel_mask = 3;
    Encoder enc(kIds);
    CanFrame frames[Encoder::kStatusFrames];
    REQUIRE(enc.status(st, core::EngineCounters{}, 0, frames) == Encoder::kStatusFrames);
    StatusReadback out;
    REQUIRE(decode_status(frames, kIds, out));
    CHECK(out.fringe == n);
    CHECK(out.decision == hal::ShotDecision::MissingReadout);
    CHECK(out.branch == -1);
    CHECK(out.channel_mask == 3);
  }
  // Beyond the range the encoder saturates to a value the decoder accepts.
  hal::ShotStatus big;
  big.fringe = -9000000;
  Encoder enc(kIds);
  CanFrame frames[Encoder::kStatusFrames];
  enc.status(big, core::EngineCounters{}, 0, frames);
  StatusReadback out;
  REQUIRE(decode_status(frames, kIds, out));
  CHECK(out.fringe == -8388607);
}
