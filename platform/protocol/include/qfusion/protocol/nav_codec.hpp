// The navigation frames (output) and the navigation origin reset command
// (input) of the qfusion CAN protocol. General rules as in can_codec.hpp
// (classic CAN, DLC 8, little-endian, byte 7 CRC-8 over the data id and
// bytes 0..6, reserved bits 0); docs/can-protocol.md and the DBC
// (platform/dbc/qfusion.dbc) describe the same layout.
//
//   Navigation, id FrameIds::navigation (default 0x220), one set of
//   kNavFrames frames per block of the navigation rate ([output]
//   navigation_rate_hz), multiplexed on byte 0 bits 0-1 (DBC "M", m0..m2),
//   sent m0, m1, m2 in order. Byte 0 bits 2-7: NavCounter uint6, rolling,
//   +1 per set, the same in the 3 frames of a set. Byte 7 CRC.
//     m0 bytes 1-3 Velocity      int24  LSB 1e-4 m/s (+-838.8607 m/s, saturating
//                                       to +-(2^23-1)); 0x800000 = not available
//        bytes 4-5 VelocitySigma uint16 LSB 1e-4 m/s, saturating at 65535 (>= 6.5535 m/s;
//                                       also "not known")
//        byte  6   NavFlags      bit0 velocity saturated, bit1 position saturated,
//                                bit2 velocity sigma saturated or not known,
//                                bit3 position sigma saturated or not known, bits 4-7 reserved
//     m1 bytes 1-4 Position      int32  LSB 1e-4 m (+-214748.3647 m, saturating to
//                                       +-(2^31-1)); INT32_MIN = not available
//        bytes 5-6 PositionSigma uint16 LSB 1e-2 m, saturating at 65535 (>= 655.35 m;
//                                       also "not known")
//     m2 bytes 1-2 SampleCounter uint16 time of validity: the classical SampleCounter
//                                       (sample seq mod 2^16) of the sample whose state
//                                       the set carries
//        byte  3   NavResets     uint8  origin resets applied, mod 2^8
//        bytes 4-6 reserved (0)
//   Values are rounded half away from zero; a saturated value keeps its sign
//   and sets its NavFlags bit (the encoder counts every saturation).
//
//   Navigation reset command, id FrameIds::nav_reset (default 0x120), input,
//   accepted only with FrameIds::nav_reset_enabled ([can] nav_reset_enabled):
//     byte  0    Command      1 = reset the position origin; anything else OutOfRange
//     byte  1    ResetCounter uint8 rolling; the first command after a start is
//                             accepted with any counter, then d = (counter - last
//                             accepted) mod 2^8 must be 1..127; 0 (a repeat) and
//                             128..255 (an old frame replayed) are BadCounter
//     bytes 2-6  reserved (0), else OutOfRange
//     byte  7    CRC
//   Checked in the order DLC (WrongDlc), CRC (BadCrc), command and reserved
//   bytes (OutOfRange), counter (BadCounter); a refused command changes no
//   state. CAN has no authentication: anyone on the bus can send this frame.
#pragma once

#include <cstdint>

#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::protocol {

inline constexpr int kNavFrames = 3;
inline constexpr std::uint8_t kNavResetCommand = 1;

namespace nav_flags {
inline constexpr std::uint8_t kVelocitySaturated = 1u << 0;
inline constexpr std::uint8_t kPositionSaturated = 1u << 1;
inline constexpr std::uint8_t kVelocitySigmaSaturated = 1u << 2;
inline constexpr std::uint8_t kPositionSigmaSaturated = 1u << 3;
inline constexpr std::uint8_t kMask = 0x0F;
}  // namespace nav_flags

// What a navigation set carries (encoder input, readback output).
struct NavState {
  double velocity = 0.0;        // m/s
  double velocity_sigma = 0.0;  // m/s
  double position = 0.0;        // m
  double position_sigma = 0.0;  // m
  std::uint32_t seq = 0;        // classical sample seq (sent mod 2^16)
  std::uint64_t resets = 0;     // origin resets applied (sent mod 2^8)
};

struct NavReadback {
  NavState state{};       // velocity / position NaN when "not available"
  std::uint8_t counter = 0;  // NavCounter (6 bits)
  std::uint8_t flags = 0;    // NavFlags
};

// Saturations counted by the encoder, per signal.
struct NavSaturations {
  std::uint64_t velocity = 0, position = 0, velocity_sigma = 0, position_sigma = 0;
  std::uint64_t total() const { return velocity + position + velocity_sigma + position_sigma; }
};

class NavEncoder {
 public:
  explicit NavEncoder(const FrameIds& ids) : id_(ids.navigation) {}
  // Writes the kNavFrames frames of one set (m0..m2).
  void encode(const NavState& s, CanFrame out[kNavFrames]);
  const NavSaturations& saturations() const { return sat_; }

 private:
  std::uint32_t id_;
  std::uint8_t counter_ = 0;  // 6 bits
  NavSaturations sat_{};
};

// One complete set: frames[0..2] must be m0..m2 on the navigation id with the
// same counter, valid CRCs and reserved bits 0. False otherwise.
bool decode_navigation(const CanFrame frames[kNavFrames], const FrameIds& ids, NavReadback& out);

// Reassembles navigation sets from a frame stream, like StatusAssembler.
class NavAssembler {
 public:
  explicit NavAssembler(const FrameIds& ids) : ids_(ids) {}
  bool push(const CanFrame& f, NavReadback& out);
  std::uint64_t broken_sets() const { return set_.broken_sets(); }

 private:
  FrameIds ids_;
  MuxSetCollector<kNavFrames> set_;
};

// The classical samples per navigation set for a navigation rate, or 0 when
// the rate is 0 (off) or is not the classical rate divided by a whole number
// (within 1e-9 relative) -- the configuration refuses those.
std::uint32_t nav_every(double classical_rate_hz, double navigation_rate_hz);

// A navigation reset command frame with the given counter (for senders and tests).
CanFrame nav_reset_command(const FrameIds& ids, std::uint8_t counter);

}  // namespace qfusion::protocol
