// Limits shared by the core, the protocol and the tools: one place for each.
#pragma once

#include <cstdint>

namespace qfusion::core {

// The classical accelerometer's full scale, which the CAN frame also carries
// (+-2000 m/s^2): no configured range, bias or sample may exceed it.
inline constexpr double kClassicalFullScale = 2000.0;

// Timestamps are int64 nanoseconds; anything beyond +-2^62 ns (about 146
// years) is treated as corrupt, which keeps every difference of two valid
// times free of overflow.
inline constexpr std::int64_t kMaxAbsTimeNs = (std::int64_t{1} << 62) - 1;

constexpr bool time_in_range(std::int64_t t) { return t >= -kMaxAbsTimeNs && t <= kMaxAbsTimeNs; }

}  // namespace qfusion::core
