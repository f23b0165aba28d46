// CAN frame codec; layouts in can_codec.hpp and docs/can-protocol.md.
#include "qfusion/protocol/can_codec.hpp"

#include <limits>

#include "qfusion/core/dmath.hpp"

namespace qfusion::protocol {
namespace {

namespace dm = core::dm;

constexpr std::int32_t kNa32 = std::numeric_limits<std::int32_t>::min();
constexpr std::int32_t kNa24 = -(1 << 23);
constexpr std::int32_t kMax24 = (1 << 23) - 1;
constexpr std::int32_t kClassicalMaxRaw = 2'000'000'000;
constexpr double kSignalLsb = 1.0 / 4194304.0;  // 2^-22
constexpr double kSignalScale = 4194304.0;      // 2^22
constexpr double kLn10 = 2.302585092994045684;

void put_u16(std::uint8_t* d, std::uint32_t v) {
  d[0] = static_cast<std::uint8_t>(v & 0xFFu);
  d[1] = static_cast<std::uint8_t>((v >> 8) & 0xFFu);
}
void put_u24(std::uint8_t* d, std::uint32_t v) {
  put_u16(d, v);
  d[2] = static_cast<std::uint8_t>((v >> 16) & 0xFFu);
}
void put_u32(std::uint8_t* d, std::uint32_t v) {
  put_u24(d, v);
  d[3] = static_cast<std::uint8_t>((v >> 24) & 0xFFu);
}
std::uint32_t get_u16(const std::uint8_t* d) {
  return static_cast<std::uint32_t>(d[0]) | (static_cast<std::uint32_t>(d[1]) << 8);
}
std::uint32_t get_u24(const std::uint8_t* d) { return get_u16(d) | (static_cast<std::uint32_t>(d[2]) << 16); }
std::uint32_t get_u32(const std::uint8_t* d) { return get_u24(d) | (static_cast<std::uint32_t>(d[3]) << 24); }
std::int32_t get_i24(const std::uint8_t* d) {
  const std::uint32_t u = get_u24(d);
  return (u & 0x800000u) != 0 ? static_cast<std::int32_t>(u) - (1 << 24) : static_cast<std::int32_t>(u);
}
std::int32_t get_i32(const std::uint8_t* d) { return static_cast<std::int32_t>(get_u32(d)); }

// Rounds x / lsb half away from zero and saturates to [lo, hi]; NaN -> na.
std::int64_t quantise(double x, double scale, std::int64_t lo, std::int64_t hi, std::int64_t na) {
  if (x != x) return na;
  const double q = dm::round_half_away(x * scale);
  if (q <= static_cast<double>(lo)) return lo;
  if (q >= static_cast<double>(hi)) return hi;
  return static_cast<std::int64_t>(q);
}

void seal(CanFrame& f) {
  f.dlc = 8;
  f.data[7] = frame_crc(f.id, f.data);
}

bool frame_ok(const CanFrame& f, std::uint32_t id) {
  return f.id == id && f.dlc == 8 && frame_crc(f.id, f.data) == f.data[7];
}

constexpr std::uint8_t kClassicalStatusMask = 0x07;
constexpr std::uint8_t kFusedFlagsMask = 0xFF;  // hal::fused_flags bits 0-7

}  // namespace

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

std::uint8_t crc8(const std::uint8_t* data, std::size_t n, std::uint8_t init) {
  std::uint32_t crc = init;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= data[i];
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x80u) != 0 ? ((crc << 1) ^ 0x1Du) & 0xFFu : (crc << 1) & 0xFFu;
    }
  }
  return static_cast<std::uint8_t>(crc ^ 0xFFu);
}

std::uint8_t frame_crc(std::uint32_t id, const std::uint8_t data[8]) {
  std::uint8_t buf[11];
  put_u32(buf, id);
  for (int i = 0; i < 7; ++i) buf[4 + i] = data[i];
  return crc8(buf, sizeof buf, 0xFF);
}

// ------------------------------------------------------------ Decoder ----

Decoder::Decoder(const FrameIds& ids) : ids_(ids) {}

void Decoder::reset() {
  counters_ = {};
  have_classical_ = false;
  last_counter_ = 0;
  last_classical_seq_ = 0;
  stale_run_ = 0;
  have_readout_[0] = have_readout_[1] = false;
  last_readout_seq_[0] = last_readout_seq_[1] = 0;
}

Reject Decoder::decode(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, std::uint32_t latest_trigger_seq,
                       hal::InputEvent& out) {
  ++counters_.frames;
  Reject r = Reject::UnknownId;
  if (f.id == ids_.classical) {
    r = decode_classical(f, t, src, out);
  } else if (f.id == ids_.readout[0]) {
    r = decode_readout(f, 0, t, latest_trigger_seq, out);
  } else if (f.id == ids_.readout[1]) {
    r = decode_readout(f, 1, t, latest_trigger_seq, out);
  }
  if (r == Reject::None) {
    ++counters_.accepted;
  } else {
    ++counters_.rejected[static_cast<int>(r)];
  }
  return r;
}

Reject Decoder::decode_classical(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, hal::InputEvent& out) {
  if (f.dlc != 8) return Reject::WrongDlc;
  if (frame_crc(f.id, f.data) != f.data[7]) return Reject::BadCrc;
  const std::int32_t raw = get_i32(f.data);
  const bool na = raw == kNa32;
  if (!na && (raw > kClassicalMaxRaw || raw < -kClassicalMaxRaw)) return Reject::OutOfRange;
  const std::uint8_t status = f.data[6];
  if ((status & ~kClassicalStatusMask) != 0) return Reject::OutOfRange;

  const auto counter = static_cast<std::uint16_t>(get_u16(f.data + 4));
  std::uint32_t seq = counter;
  if (have_classical_) {
    const auto d = static_cast<std::uint16_t>(counter - last_counter_);
    if (d == 0) {
      stale_run_ = 0;
      return Reject::BadCounter;
    }
    if (d >= 0x8000u) {
      if (++stale_run_ <= kResyncAfter) return Reject::BadCounter;
      ++counters_.classical_resyncs;
    } else {
      counters_.classical_gaps += d - 1u;
    }
    stale_run_ = 0;
    seq = last_classical_seq_ + d;
  }
  have_classical_ = true;
  last_counter_ = counter;
  last_classical_seq_ = seq;
  if (na) ++counters_.not_available;

  out = hal::InputEvent{};
  out.kind = hal::InputEvent::Kind::Classical;
  out.classical.t = t;
  out.classical.accel = na ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(raw) / 1e6;
  out.classical.seq = seq;
  out.classical.status = status;
  out.classical.time_source = src;
  return Reject::None;
}

Reject Decoder::decode_readout(const CanFrame& f, int channel, hal::TimeNs t, std::uint32_t latest_trigger_seq,
                               hal::InputEvent& out) {
  if (f.dlc != 8) return Reject::WrongDlc;
  if (frame_crc(f.id, f.data) != f.data[7]) return Reject::BadCrc;
  if (f.data[6] != static_cast<std::uint8_t>(channel)) return Reject::OutOfRange;  // channel + reserved bits
  const std::int32_t raw = get_i24(f.data);
  const bool na = raw == kNa24;
  const std::uint32_t atoms = get_u16(f.data + 3);
  const std::uint8_t counter = f.data[5];

  // The trigger seq congruent to counter mod 2^8 nearest to latest_trigger_seq.
  const auto k = static_cast<std::uint8_t>(static_cast<std::uint8_t>(latest_trigger_seq) - counter);
  std::uint32_t seq = latest_trigger_seq;
  if (k != 0) {
    const std::uint32_t back = k;          // latest - back is congruent
    const std::uint32_t fwd = 256u - back;  // latest + fwd is congruent
    const bool can_back = latest_trigger_seq >= back;
    const bool can_fwd = latest_trigger_seq <= std::numeric_limits<std::uint32_t>::max() - fwd;
    if (can_back && (back <= fwd || !can_fwd)) {
      seq = latest_trigger_seq - back;
    } else {
      seq = latest_trigger_seq + fwd;
    }
  }
  if (have_readout_[channel]) {
    const std::uint32_t last = last_readout_seq_[channel];
    if (seq <= last) return Reject::BadCounter;  // repeat or stale
    counters_.readout_gaps += seq - last - 1u;
  }
  have_readout_[channel] = true;
  last_readout_seq_[channel] = seq;
  if (na) ++counters_.not_available;

  out = hal::InputEvent{};
  out.kind = hal::InputEvent::Kind::Readout;
  out.readout.t_rx = t;
  out.readout.seq = seq;
  out.readout.channel = static_cast<std::uint8_t>(channel);
  out.readout.signal = na ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(raw) * kSignalLsb;
  out.readout.atoms = static_cast<double>(atoms);
  return Reject::None;
}

// ------------------------------------------------------------ Encoder ----

Encoder::Encoder(const FrameIds& ids) : ids_(ids) {}

CanFrame Encoder::classical(const hal::ClassicalSample& s) {
  CanFrame f{};
  f.id = ids_.classical;
  std::uint8_t status = s.status & kClassicalStatusMask;
  std::int32_t raw = kNa32;
  if (dm::is_finite(s.accel)) {
    double a = s.accel;
    if (a > 2000.0) {
      a = 2000.0;
      status |= hal::classical_status::kSaturated;
    } else if (a < -2000.0) {
      a = -2000.0;
      status |= hal::classical_status::kSaturated;
    }
    raw = static_cast<std::int32_t>(quantise(a, 1e6, -kClassicalMaxRaw, kClassicalMaxRaw, 0));
  }
  put_u32(f.data, static_cast<std::uint32_t>(raw));
  put_u16(f.data + 4, s.seq & 0xFFFFu);
  f.data[6] = status;
  seal(f);
  return f;
}

CanFrame Encoder::readout(const hal::ShotReadout& r) {
  CanFrame f{};
  f.id = ids_.readout[r.channel & 1u];
  const auto raw = static_cast<std::int32_t>(quantise(r.signal, kSignalScale, -kMax24, kMax24, kNa24));
  put_u24(f.data, static_cast<std::uint32_t>(raw));
  std::uint32_t atoms = 0;
  if (dm::is_finite(r.atoms) && r.atoms > 0.0) {
    atoms = static_cast<std::uint32_t>(quantise(r.atoms, 1.0, 0, 65535, 0));
  }
  put_u16(f.data + 3, atoms);
  f.data[5] = static_cast<std::uint8_t>(r.seq & 0xFFu);
  f.data[6] = static_cast<std::uint8_t>(r.channel & 0x03u);
  seal(f);
  return f;
}

CanFrame Encoder::fused(const hal::FusedOutput& o) {
  CanFrame f{};
  f.id = ids_.fused;
  const auto raw = static_cast<std::int32_t>(
      quantise(o.accel, 1e6, -std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::max(), kNa32));
  put_u32(f.data, static_cast<std::uint32_t>(raw));
  std::uint32_t sigma = 4095;
  if (o.accel_sigma == o.accel_sigma) sigma = static_cast<std::uint32_t>(quantise(o.accel_sigma, 1e6, 0, 4095, 4095));
  put_u16(f.data + 4, sigma | (static_cast<std::uint32_t>(fused_counter_ & 0x0Fu) << 12));
  fused_counter_ = static_cast<std::uint8_t>((fused_counter_ + 1u) & 0x0Fu);
  f.data[6] = static_cast<std::uint8_t>(o.flags & kFusedFlagsMask);
  seal(f);
  return f;
}

int Encoder::status(const hal::ShotStatus& st, const core::EngineCounters& c, std::uint16_t health,
                    CanFrame out[kStatusFrames]) {
  for (int i = 0; i < kStatusFrames; ++i) {
    out[i] = CanFrame{};
    out[i].id = ids_.status;
    out[i].data[0] = static_cast<std::uint8_t>((status_counter_ << 2) | static_cast<unsigned>(i));
  }
  status_counter_ = static_cast<std::uint8_t>((status_counter_ + 1u) & 0x3Fu);

  // m0: decision
  {
    std::uint8_t* d = out[0].data;
    const double fr = static_cast<double>(st.fringe);
    put_u24(d + 1, static_cast<std::uint32_t>(static_cast<std::int32_t>(quantise(fr, 1.0, -kMax24, kMax24, 0))));
    const auto decision = static_cast<std::uint32_t>(st.decision) & 0x0Fu;
    const std::uint32_t branch = st.branch > 0 ? 1u : (st.branch < 0 ? 3u : 0u);
    d[4] = static_cast<std::uint8_t>(decision | (branch << 4) | ((st.channel_mask & 0x03u) << 6));
    std::uint32_t pw = 0;
    if (st.p_wrong <= 0.0) {
      pw = 255;
    } else if (st.p_wrong < 1.0) {  // NaN and >= 1 stay 0 (worst)
      const double nl = -dm::log(st.p_wrong) / kLn10;
      pw = static_cast<std::uint32_t>(quantise(nl, 4.0, 0, 255, 0));
    }
    d[5] = static_cast<std::uint8_t>(pw);
    d[6] = static_cast<std::uint8_t>(quantise(st.margin, 2.0, 0, 255, 0));
  }
  // m1: bias, classical faults
  {
    std::uint8_t* d = out[1].data;
    const auto b = static_cast<std::int32_t>(quantise(st.bias, 1e9, -std::numeric_limits<std::int32_t>::max(),
                                                      std::numeric_limits<std::int32_t>::max(), kNa32));
    put_u32(d + 1, static_cast<std::uint32_t>(b));
    const std::uint64_t cf = c.classical_held_nonfinite + c.classical_held_range + c.classical_dropped_time +
                             c.classical_seq_gaps + c.classical_time_gaps;
    put_u16(d + 5, static_cast<std::uint32_t>(cf & 0xFFFFu));
  }
  // m2: scale factor, bias sigma
  {
    std::uint8_t* d = out[2].data;
    const auto s = static_cast<std::int32_t>(quantise(st.scale_factor, 1e8, -kMax24, kMax24, kNa24));
    put_u24(d + 1, static_cast<std::uint32_t>(s));
    std::uint32_t bs = 0xFFFFFFu;
    if (st.bias_sigma == st.bias_sigma) bs = static_cast<std::uint32_t>(quantise(st.bias_sigma, 1e9, 0, 0xFFFFFF, 0xFFFFFF));
    put_u24(d + 4, bs);
  }
  // m3: health, fault counters
  {
    std::uint8_t* d = out[3].data;
    put_u16(d + 1, health);
    const std::uint64_t rejected = c.shots_total() - c.shot_count(hal::ShotDecision::Accepted);
    put_u16(d + 3, static_cast<std::uint32_t>(rejected & 0xFFFFu));
    const std::uint64_t tf = c.trigger_glitches + c.triggers_dropped_time + c.triggers_overflow;
    const std::uint64_t rf = c.readouts_no_trigger + c.readouts_duplicate + c.readouts_bad_channel + c.readouts_late;
    d[5] = static_cast<std::uint8_t>(tf & 0xFFu);
    d[6] = static_cast<std::uint8_t>(rf & 0xFFu);
  }
  for (int i = 0; i < kStatusFrames; ++i) seal(out[i]);
  return kStatusFrames;
}

// ----------------------------------------------------------- Readback ----

bool decode_fused(const CanFrame& f, const FrameIds& ids, hal::FusedOutput& out) {
  if (!frame_ok(f, ids.fused)) return false;
  out = hal::FusedOutput{};
  const std::int32_t raw = get_i32(f.data);
  out.accel = raw == kNa32 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(raw) / 1e6;
  const std::uint32_t w = get_u16(f.data + 4);
  out.accel_sigma = static_cast<double>(w & 0x0FFFu) / 1e6;
  out.seq = w >> 12;
  out.flags = f.data[6];
  return true;
}

bool decode_status(const CanFrame frames[Encoder::kStatusFrames], const FrameIds& ids, StatusReadback& out) {
  for (int i = 0; i < Encoder::kStatusFrames; ++i) {
    if (!frame_ok(frames[i], ids.status)) return false;
    if ((frames[i].data[0] & 0x03u) != static_cast<unsigned>(i)) return false;
    if ((frames[i].data[0] >> 2) != (frames[0].data[0] >> 2)) return false;
  }
  // Codes the encoder never sends (docs/can-protocol.md ranges): fringe
  // -2^23, a decision >= kCount, branch code 2 (docs/fuzzing.md, finding 2).
  const std::uint8_t* m0 = frames[0].data;
  if (get_i24(m0 + 1) == kNa24) return false;
  if ((m0[4] & 0x0Fu) >= static_cast<unsigned>(hal::ShotDecision::kCount)) return false;
  if (((m0[4] >> 4) & 0x03u) == 2u) return false;
  out = StatusReadback{};
  out.counter = static_cast<std::uint8_t>(frames[0].data[0] >> 2);
  const std::uint8_t* d0 = frames[0].data;
  out.fringe = get_i24(d0 + 1);
  out.decision = static_cast<hal::ShotDecision>(d0[4] & 0x0Fu);
  const unsigned br = (d0[4] >> 4) & 0x03u;
  out.branch = static_cast<std::int8_t>(br == 1 ? 1 : (br == 3 ? -1 : 0));
  out.channel_mask = static_cast<std::uint8_t>((d0[4] >> 6) & 0x03u);
  if (d0[5] == 255) {
    out.p_wrong = 0.0;
  } else {
    out.p_wrong = dm::exp(-static_cast<double>(d0[5]) * 0.25 * kLn10);
  }
  out.margin = static_cast<double>(d0[6]) * 0.5;
  const std::uint8_t* d1 = frames[1].data;
  const std::int32_t b = get_i32(d1 + 1);
  out.bias = b == kNa32 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(b) / 1e9;
  out.classical_faults = static_cast<std::uint16_t>(get_u16(d1 + 5));
  const std::uint8_t* d2 = frames[2].data;
  const std::int32_t s = get_i24(d2 + 1);
  out.scale_factor = s == kNa24 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(s) / 1e8;
  out.bias_sigma = static_cast<double>(get_u24(d2 + 4)) / 1e9;
  const std::uint8_t* d3 = frames[3].data;
  out.health_flags = static_cast<std::uint16_t>(get_u16(d3 + 1));
  out.shots_rejected = static_cast<std::uint16_t>(get_u16(d3 + 3));
  out.trigger_faults = d3[5];
  out.readout_faults = d3[6];
  return true;
}

bool StatusAssembler::push(const CanFrame& f, StatusReadback& out) {
  if (!frame_ok(f, ids_.status)) {
    if (have_ > 0) ++broken_;
    have_ = 0;
    return false;
  }
  const int mux = f.data[0] & 0x03;
  if (mux == 0) {
    if (have_ > 0) ++broken_;
    parts_[0] = f;
    have_ = 1;
    return false;
  }
  if (have_ == 0 || mux != have_ || (f.data[0] >> 2) != (parts_[0].data[0] >> 2)) {
    ++broken_;
    have_ = 0;
    return false;
  }
  parts_[have_++] = f;
  if (have_ < Encoder::kStatusFrames) return false;
  have_ = 0;
  return decode_status(parts_, ids_, out);
}

}  // namespace qfusion::protocol
