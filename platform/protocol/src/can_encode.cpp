// CAN frame encoder: samples, readouts, fused outputs and status frames to
// their frames (layouts in can_codec.hpp).
#include "qfusion/protocol/can_codec.hpp"

#include "can_bits.hpp"

namespace qfusion::protocol {

using namespace detail;  // the shared layout helpers (can_bits.hpp)

// ------------------------------------------------------------ Encoder ----

Encoder::Encoder(const FrameIds& ids) : ids_(ids) {}

namespace {

// A sample's Accel code (saturated at full scale, with the saturated bit set)
// and its Status byte: the same in the classical and the batch frame.
std::int32_t classical_code(const hal::ClassicalSample& s, std::uint8_t& status) {
  status = s.status & kClassicalStatusMask;
  if (!dm::is_finite(s.accel)) return kNa32;
  double a = s.accel;
  if (a > kFullScale) {
    a = kFullScale;
    status |= hal::classical_status::kSaturated;
  } else if (a < -kFullScale) {
    a = -kFullScale;
    status |= hal::classical_status::kSaturated;
  }
  return static_cast<std::int32_t>(quantise(a, 1e6, -kClassicalMaxRaw, kClassicalMaxRaw, 0));
}

}  // namespace

CanFrame Encoder::classical(const hal::ClassicalSample& s) {
  CanFrame f{};
  f.id = ids_.classical;
  std::uint8_t status = 0;
  const std::int32_t raw = classical_code(s, status);
  put_u32(f.data, static_cast<std::uint32_t>(raw));
  put_u16(f.data + 4, s.seq & 0xFFFFu);
  f.data[6] = status;
  seal(f);
  return f;
}

bool Encoder::classical_batch(const hal::ClassicalSample* s, int n, std::uint32_t last_sample_age_us, CanFrame& out) {
  const std::uint8_t len = batch_frame_length(n);
  if (len == 0 || s == nullptr) return false;
  CanFrame f{};
  f.id = ids_.classical_batch;
  f.flags = kCanFdFdf | kCanFdBrs;
  f.dlc = len;
  put_u16(f.data, s[0].seq & 0xFFFFu);
  f.data[2] = static_cast<std::uint8_t>(n);
  put_u16(f.data + 4, last_sample_age_us > 0xFFFFu ? 0xFFFFu : last_sample_age_us);
  for (int i = 0; i < n; ++i) {
    std::uint8_t* r = f.data + kBatchHeaderBytes + kBatchRecordBytes * i;
    std::uint8_t status = 0;
    put_u32(r, static_cast<std::uint32_t>(classical_code(s[i], status)));
    r[4] = status;
  }
  f.data[len - 1] = frame_crc(f.id, f.data, static_cast<std::size_t>(len - 1));
  out = f;
  return true;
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

}  // namespace qfusion::protocol
