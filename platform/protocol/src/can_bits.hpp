// The byte layout helpers the CAN encoder and decoder share (little-endian
// fields, rounding and saturation, the not-available codes, the CRC seal).
// Internal to platform/protocol; the layouts are in can_codec.hpp.
#pragma once

#include <cstdint>
#include <limits>

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/limits.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::protocol::detail {

namespace dm = core::dm;

inline constexpr std::int32_t kNa32 = std::numeric_limits<std::int32_t>::min();
inline constexpr std::int32_t kNa24 = -(1 << 23);
inline constexpr std::int32_t kMax24 = (1 << 23) - 1;
inline constexpr double kFullScale = core::kClassicalFullScale;
inline constexpr auto kClassicalMaxRaw = static_cast<std::int32_t>(kFullScale * 1e6);
static_assert(kClassicalMaxRaw == 2'000'000'000, "the frame layout (can_codec.hpp) fixes +-2e9 um/s^2");
inline constexpr double kSignalLsb = 1.0 / 4194304.0;  // 2^-22
inline constexpr double kSignalScale = 4194304.0;      // 2^22
inline constexpr double kLn10 = 2.302585092994045684;

inline void put_u16(std::uint8_t* d, std::uint32_t v) {
  d[0] = static_cast<std::uint8_t>(v & 0xFFu);
  d[1] = static_cast<std::uint8_t>((v >> 8) & 0xFFu);
}
inline void put_u24(std::uint8_t* d, std::uint32_t v) {
  put_u16(d, v);
  d[2] = static_cast<std::uint8_t>((v >> 16) & 0xFFu);
}
inline void put_u32(std::uint8_t* d, std::uint32_t v) {
  put_u24(d, v);
  d[3] = static_cast<std::uint8_t>((v >> 24) & 0xFFu);
}
inline std::uint32_t get_u16(const std::uint8_t* d) {
  return static_cast<std::uint32_t>(d[0]) | (static_cast<std::uint32_t>(d[1]) << 8);
}
inline std::uint32_t get_u24(const std::uint8_t* d) { return get_u16(d) | (static_cast<std::uint32_t>(d[2]) << 16); }
inline std::uint32_t get_u32(const std::uint8_t* d) { return get_u24(d) | (static_cast<std::uint32_t>(d[3]) << 24); }
inline std::int32_t get_i24(const std::uint8_t* d) {
  const std::uint32_t u = get_u24(d);
  return (u & 0x800000u) != 0 ? static_cast<std::int32_t>(u) - (1 << 24) : static_cast<std::int32_t>(u);
}
inline std::int32_t get_i32(const std::uint8_t* d) { return static_cast<std::int32_t>(get_u32(d)); }

// Rounds x / lsb half away from zero and saturates to [lo, hi]; NaN -> na.
inline std::int64_t quantise(double x, double scale, std::int64_t lo, std::int64_t hi, std::int64_t na) {
  if (x != x) return na;
  const double q = dm::round_half_away(x * scale);
  if (q <= static_cast<double>(lo)) return lo;
  if (q >= static_cast<double>(hi)) return hi;
  return static_cast<std::int64_t>(q);
}

inline void seal(CanFrame& f) {
  f.dlc = 8;
  f.flags = 0;
  f.data[7] = frame_crc(f.id, f.data);
}

// A classic 8-byte frame on `id` with a valid CRC.
inline bool frame_ok(const CanFrame& f, std::uint32_t id) {
  return f.id == id && f.dlc == 8 && !is_fd(f) && frame_crc(f.id, f.data) == f.data[7];
}

inline constexpr std::uint8_t kClassicalStatusMask = 0x07;
inline constexpr std::uint8_t kFusedFlagsMask = 0xFF;  // hal::fused_flags bits 0-7


}  // namespace qfusion::protocol::detail
