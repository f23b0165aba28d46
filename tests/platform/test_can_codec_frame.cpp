// CAN codec frame basics: CRC-8/SAE-J1850 known answers and the frame CRC,
// and the classical frame's layout (the worked example of docs/can-protocol.md).
#include <catch2/catch.hpp>

#include <cstdint>
#include <cstring>

#include "can_codec_fixtures.hpp"
#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
using namespace qfusion::protocol::codec_test;
namespace hal = qfusion::hal;

namespace {
// The definition, one bit at a time (polynomial 0x1D, MSB first, xor-out
// 0xFF): what the sliced table lookups must equal.
std::uint8_t crc8_bitwise(const std::uint8_t* d, std::size_t n, std::uint8_t init) {
  unsigned c = init;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= d[i];
    for (int b = 0; b < 8; ++b) c = (c & 0x80u) != 0 ? ((c << 1) ^ 0x1Du) & 0xFFu : (c << 1) & 0xFFu;
  }
  return static_cast<std::uint8_t>(c ^ 0xFFu);
}
}  // namespace

// Every length 0..72 (below, at and past each 8-byte step, FD's 64 bytes
// and more), every start value, pseudo-random bytes (a fixed LCG).
TEST_CASE("CRC-8 eight bytes per step equals the bitwise definition at every length and init") {
  std::uint8_t buf[72];
  std::uint32_t x = 12345u;
  int mismatches = 0;
  for (int round = 0; round < 8; ++round) {
    for (auto& b : buf) {
      x = x * 1664525u + 1013904223u;
      b = static_cast<std::uint8_t>(x >> 24);
    }
    for (std::size_t n = 0; n <= sizeof buf; ++n)
      for (unsigned init = 0; init < 256; ++init)
        if (crc8(buf, n, static_cast<std::uint8_t>(init)) != crc8_bitwise(buf, n, static_cast<std::uint8_t>(init)))
          ++mismatches;
  }
  CHECK(mismatches == 0);
}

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

TEST_CASE("classical frame layout and worked example") {
  Encoder enc(kIds);
  const CanFrame f = enc.classical(classical(1.0, 42));
  CHECK(f.id == 0x100);
  CHECK(f.dlc == 8);
  const std::uint8_t expect[8] = {0x40, 0x42, 0x0F, 0x00, 0x2A, 0x00, 0x00, 0x5E};
  CHECK(std::memcmp(f.data, expect, 8) == 0);
}
