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

// Table-driven (one lookup per byte, not 8 shifts): the decoder checks every
// input frame, at 4 kHz 500 batch frames of 48 bytes a second; the bitwise
// loop was 56 % of qfusiond's simulated-backend CPU there (perf).
namespace {
struct Crc8Table {
  std::uint8_t t[256];
  constexpr Crc8Table() : t{} {
    for (unsigned v = 0; v < 256; ++v) {
      unsigned c = v;
      for (int b = 0; b < 8; ++b) c = (c & 0x80u) != 0 ? ((c << 1) ^ 0x1Du) & 0xFFu : (c << 1) & 0xFFu;
      t[v] = static_cast<std::uint8_t>(c);
    }
  }
};
constexpr Crc8Table kCrc8{};
}  // namespace

std::uint8_t crc8(const std::uint8_t* data, std::size_t n, std::uint8_t init) {
  std::uint8_t crc = init;
  for (std::size_t i = 0; i < n; ++i) crc = kCrc8.t[crc ^ data[i]];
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
