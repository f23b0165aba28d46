// Navigation frames and the navigation reset command (layouts in nav_codec.hpp).
#include "qfusion/protocol/nav_codec.hpp"

#include <limits>

#include "can_bits.hpp"

namespace qfusion::protocol {

using namespace detail;  // the shared layout helpers (can_bits.hpp)

namespace {

constexpr std::int64_t kMax32 = std::numeric_limits<std::int32_t>::max();

// A signed value: rounded, saturated to +-hi (bit set, counted); NaN -> na.
std::int64_t signed_code(double x, double scale, std::int64_t hi, std::int64_t na, std::uint8_t bit,
                         std::uint8_t& flags, std::uint64_t& count) {
  if (x != x) return na;
  const std::int64_t q = quantise(x, scale, -hi, hi, na);
  if (q == hi || q == -hi) {
    // Exactly +-hi LSB is in range; only what rounds beyond it saturates.
    const double r = dm::round_half_away(x * scale);
    if (r > static_cast<double>(hi) || r < static_cast<double>(-hi)) {
      flags |= bit;
      ++count;
    }
  }
  return q;
}

// A sigma: rounded, saturated at 65535 (bit set, counted); NaN or negative
// (not known) -> 65535 with the bit set, not counted as a saturation.
std::uint32_t sigma_code(double x, double scale, std::uint8_t bit, std::uint8_t& flags, std::uint64_t& count) {
  if (!(x >= 0.0)) {
    flags |= bit;
    return 0xFFFFu;
  }
  const double r = dm::round_half_away(x * scale);
  if (r > 65535.0) {
    flags |= bit;
    ++count;
    return 0xFFFFu;
  }
  return static_cast<std::uint32_t>(r);
}

}  // namespace

void NavEncoder::encode(const NavState& s, CanFrame out[kNavFrames]) {
  for (int i = 0; i < kNavFrames; ++i) {
    out[i] = CanFrame{};
    out[i].id = id_;
    out[i].data[0] = static_cast<std::uint8_t>((counter_ << 2) | static_cast<unsigned>(i));
  }
  counter_ = static_cast<std::uint8_t>((counter_ + 1u) & 0x3Fu);
  std::uint8_t flags = 0;
  const auto v = signed_code(s.velocity, 1e4, kMax24, kNa24, nav_flags::kVelocitySaturated, flags, sat_.velocity);
  const auto p = signed_code(s.position, 1e4, kMax32, kNa32, nav_flags::kPositionSaturated, flags, sat_.position);
  const auto vs = sigma_code(s.velocity_sigma, 1e4, nav_flags::kVelocitySigmaSaturated, flags, sat_.velocity_sigma);
  const auto ps = sigma_code(s.position_sigma, 1e2, nav_flags::kPositionSigmaSaturated, flags, sat_.position_sigma);
  put_u24(out[0].data + 1, static_cast<std::uint32_t>(static_cast<std::int32_t>(v)));
  put_u16(out[0].data + 4, vs);
  out[0].data[6] = flags;
  put_u32(out[1].data + 1, static_cast<std::uint32_t>(static_cast<std::int32_t>(p)));
  put_u16(out[1].data + 5, ps);
  put_u16(out[2].data + 1, s.seq & 0xFFFFu);
  out[2].data[3] = static_cast<std::uint8_t>(s.resets & 0xFFu);
  for (int i = 0; i < kNavFrames; ++i) seal(out[i]);
}

bool decode_navigation(const CanFrame frames[kNavFrames], const FrameIds& ids, NavReadback& out) {
  for (int i = 0; i < kNavFrames; ++i) {
    if (!frame_ok(frames[i], ids.navigation)) return false;
    if ((frames[i].data[0] & 0x03u) != static_cast<unsigned>(i)) return false;
    if ((frames[i].data[0] >> 2) != (frames[0].data[0] >> 2)) return false;
  }
  const std::uint8_t* m0 = frames[0].data;
  const std::uint8_t* m1 = frames[1].data;
  const std::uint8_t* m2 = frames[2].data;
  if ((m0[6] & ~nav_flags::kMask) != 0 || m2[4] != 0 || m2[5] != 0 || m2[6] != 0) return false;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  out = NavReadback{};
  out.counter = static_cast<std::uint8_t>(m0[0] >> 2);
  const std::int32_t v = get_i24(m0 + 1);
  out.state.velocity = v == kNa24 ? kNaN : static_cast<double>(v) / 1e4;
  out.state.velocity_sigma = static_cast<double>(get_u16(m0 + 4)) / 1e4;
  out.flags = m0[6];
  const std::int32_t p = get_i32(m1 + 1);
  out.state.position = p == kNa32 ? kNaN : static_cast<double>(p) / 1e4;
  out.state.position_sigma = static_cast<double>(get_u16(m1 + 5)) / 1e2;
  out.state.seq = get_u16(m2 + 1);
  out.state.resets = m2[3];
  return true;
}

bool NavAssembler::push(const CanFrame& f, NavReadback& out) {
  if (!set_.add(f, ids_.navigation)) return false;
  if (decode_navigation(set_.frames(), ids_, out)) return true;
  set_.count_broken();  // a complete set out of its ranges
  return false;
}

std::uint32_t nav_every(double classical_rate_hz, double navigation_rate_hz) {
  if (!(navigation_rate_hz > 0.0) || !(classical_rate_hz > 0.0) || !dm::is_finite(classical_rate_hz)) return 0;
  const double n = classical_rate_hz / navigation_rate_hz;
  const double r = dm::round_half_away(n);
  if (r < 1.0 || r > 1e9 || (n > r ? n - r : r - n) > 1e-9 * r) return 0;
  return static_cast<std::uint32_t>(r);
}

CanFrame nav_reset_command(const FrameIds& ids, std::uint8_t counter) {
  CanFrame f{};
  f.id = ids.nav_reset;
  f.data[0] = kNavResetCommand;
  f.data[1] = counter;
  seal(f);
  return f;
}

Reject Decoder::decode_nav_reset(const CanFrame& f) {
  if (f.dlc != 8 || is_fd(f)) return Reject::WrongDlc;
  if (frame_crc(f.id, f.data) != f.data[7]) return Reject::BadCrc;
  if (f.data[0] != kNavResetCommand) return Reject::OutOfRange;
  for (int k = 2; k < 7; ++k) {
    if (f.data[k] != 0) return Reject::OutOfRange;
  }
  const std::uint8_t c = f.data[1];
  if (have_nav_reset_) {
    const auto d = static_cast<std::uint8_t>(c - last_nav_reset_counter_);
    if (d == 0 || d >= 128) return Reject::BadCounter;
  }
  have_nav_reset_ = true;
  last_nav_reset_counter_ = c;
  return Reject::None;
}

}  // namespace qfusion::protocol
