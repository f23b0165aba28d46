// CAN frames: the reject reasons and the frame CRC; the encoder and the
// decoder are in can_encode.cpp and can_decode.cpp (layouts in can_codec.hpp
// and docs/can-protocol.md).
#include "qfusion/protocol/can_codec.hpp"

#include "can_bits.hpp"

namespace qfusion::protocol {

using namespace detail;  // the shared layout helpers (can_bits.hpp)

const char* to_string(Reject r) {
  switch (r) {
    case Reject::None: return "none";
    case Reject::UnknownId: return "unknown_id";
    case Reject::WrongDlc: return "wrong_dlc";
    case Reject::BadCrc: return "bad_crc";
    case Reject::OutOfRange: return "out_of_range";
    case Reject::BadCounter: return "bad_counter";
    case Reject::kCount: break;
  }
  return "invalid";
}

// ---------------------------------------------------------------- CRC ----

// Table-driven, eight bytes per step ("slicing by 8"): the decoder checks
// every input frame, at 4 kHz 500 batch frames of 48 bytes a second (the
// bitwise loop was 56 % of qfusiond's simulated-backend CPU there; one lookup
// per byte still 6 instructions a byte, 38 per classical sample). The CRC is
// linear over GF(2): after the byte d0 the state is T[c ^ d0], and after
// eight bytes it is T8[c ^ d0] ^ T7[d1] ^ ... ^ T1[d7], with Tk the table
// applied k times -- eight independent lookups instead of a chain of eight.
namespace {
struct Crc8Tables {
  std::uint8_t t[8][256];  // t[k - 1] = T applied k times
  constexpr Crc8Tables() : t{} {
    for (unsigned v = 0; v < 256; ++v) {
      unsigned c = v;
      for (int b = 0; b < 8; ++b) c = (c & 0x80u) != 0 ? ((c << 1) ^ 0x1Du) & 0xFFu : (c << 1) & 0xFFu;
      t[0][v] = static_cast<std::uint8_t>(c);
    }
    for (int k = 1; k < 8; ++k)
      for (unsigned v = 0; v < 256; ++v) t[k][v] = t[0][t[k - 1][v]];
  }
};
constexpr Crc8Tables kCrc8{};
}  // namespace

std::uint8_t crc8(const std::uint8_t* data, std::size_t n, std::uint8_t init) {
  const auto& t = kCrc8.t;
  unsigned crc = init;
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const std::uint8_t* d = data + i;
    crc = static_cast<unsigned>(t[7][crc ^ d[0]] ^ t[6][d[1]] ^ t[5][d[2]] ^ t[4][d[3]] ^ t[3][d[4]] ^
                                t[2][d[5]] ^ t[1][d[6]] ^ t[0][d[7]]);
  }
  for (; i < n; ++i) crc = t[0][crc ^ data[i]];
  return static_cast<std::uint8_t>(crc ^ 0xFFu);
}

std::uint8_t frame_crc(std::uint32_t id, const std::uint8_t data[8]) { return frame_crc(id, data, 7); }

std::uint8_t frame_crc(std::uint32_t id, const std::uint8_t* data, std::size_t n) {
  std::uint8_t idb[4];
  put_u32(idb, id);
  return crc8(data, n, static_cast<std::uint8_t>(crc8(idb, sizeof idb, 0xFF) ^ 0xFFu));
}

// ------------------------------------------------------ FD lengths ----

bool is_fd_length(std::size_t len) { return len <= 64 && fd_length_at_least(len) == len; }

std::uint8_t fd_length_at_least(std::size_t len) {
  if (len <= 8) return static_cast<std::uint8_t>(len);
  if (len <= 24) return static_cast<std::uint8_t>((len + 3u) / 4u * 4u);  // 12, 16, 20, 24
  if (len <= 32) return 32;
  if (len <= 48) return 48;
  if (len <= 64) return 64;
  return 0;
}

std::int64_t classical_period_ns(double rate_hz) {
  if (!(rate_hz > 0.0) || !dm::is_finite(rate_hz)) return kDefaultClassicalPeriodNs;
  const double p = dm::round_half_away(1e9 / rate_hz);
  if (p < 1.0) return 1;
  return p > 1e18 ? 1'000'000'000'000'000'000 : static_cast<std::int64_t>(p);
}

std::uint8_t batch_frame_length(int n) {
  if (n < 1 || n > kMaxBatchSamples) return 0;
  return fd_length_at_least(static_cast<std::size_t>(kBatchHeaderBytes + kBatchRecordBytes * n + 1));
}

}  // namespace qfusion::protocol
