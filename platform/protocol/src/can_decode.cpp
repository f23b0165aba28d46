// CAN frame decoder: input frames to events with their counters, and the
// readback of the output frames (layouts in can_codec.hpp).
#include "qfusion/protocol/can_codec.hpp"

#include <limits>

#include "can_bits.hpp"

namespace qfusion::protocol {

using namespace detail;  // the shared layout helpers (can_bits.hpp)

// ------------------------------------------------------------ Decoder ----

namespace {

// The period used to stamp batch samples: the default for <= 0, at most 1 s
// (so t - age - 10 * period cannot overflow its offset).
std::int64_t batch_period(std::int64_t p) {
  if (p <= 0) return kDefaultClassicalPeriodNs;
  return p > 1'000'000'000 ? 1'000'000'000 : p;
}

// t - off, saturating at the lowest time (hostile stamps never wrap).
hal::TimeNs earlier(hal::TimeNs t, std::int64_t off) {
  return t < std::numeric_limits<hal::TimeNs>::min() + off ? std::numeric_limits<hal::TimeNs>::min() : t - off;
}

}  // namespace

Decoder::Decoder(const FrameIds& ids, std::int64_t classical_period_ns)
    : ids_(ids), period_ns_(batch_period(classical_period_ns)) {}

void Decoder::reset() {
  counters_ = {};
  have_classical_ = false;
  last_counter_ = 0;
  last_classical_seq_ = 0;
  stale_run_ = 0;
  have_readout_[0] = have_readout_[1] = false;
  last_readout_seq_[0] = last_readout_seq_[1] = 0;
  nav_reset_ = false;
  have_nav_reset_ = false;
  last_nav_reset_counter_ = 0;
}

Reject Decoder::decode(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, std::uint32_t latest_trigger_seq,
                       hal::InputEvent (&out)[kMaxFrameEvents], int& count, bool crc_checked) {
  ++counters_.frames;
  count = 0;
  nav_reset_ = false;
  Reject r = Reject::UnknownId;
  if (f.id == ids_.classical) {
    r = decode_classical(f, t, src, out[0]);
    if (r == Reject::None) count = 1;
  } else if (f.id == ids_.classical_batch) {
    r = decode_batch(f, t, src, crc_checked, out, count);
  } else if (f.id == ids_.readout[0]) {
    r = decode_readout(f, 0, t, latest_trigger_seq, out[0]);
    if (r == Reject::None) count = 1;
  } else if (f.id == ids_.readout[1]) {
    r = decode_readout(f, 1, t, latest_trigger_seq, out[0]);
    if (r == Reject::None) count = 1;
  } else if (f.id == ids_.nav_reset) {
    if (ids_.nav_reset_enabled) {
      r = decode_nav_reset(f);
      nav_reset_ = r == Reject::None;
      if (nav_reset_) ++counters_.nav_reset_accepted;
      else ++counters_.nav_reset_refused[static_cast<int>(r)];
    } else {
      ++counters_.nav_reset_disabled;
    }
  }
  if (r == Reject::None) {
    ++counters_.accepted;
  } else {
    ++counters_.rejected[static_cast<int>(r)];
  }
  return r;
}

Reject Decoder::decode(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, std::uint32_t latest_trigger_seq,
                       hal::InputEvent& out) {
  hal::InputEvent ev[kMaxFrameEvents];
  int n = 0;
  const Reject r = decode(f, t, src, latest_trigger_seq, ev, n);
  if (r == Reject::None) out = ev[0];
  return r;
}

Reject Decoder::accept_counter(std::uint16_t counter, int n, std::uint32_t& first_seq) {
  std::uint32_t seq = counter;
  if (have_classical_) {
    const auto back = static_cast<std::uint16_t>(last_counter_ - counter);
    if (back < static_cast<unsigned>(n)) {  // the frame holds the last accepted counter
      stale_run_ = 0;
      return Reject::BadCounter;
    }
    const auto d = static_cast<std::uint16_t>(counter - last_counter_);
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
  last_counter_ = static_cast<std::uint16_t>(counter + n - 1);
  last_classical_seq_ = seq + static_cast<std::uint32_t>(n - 1);
  first_seq = seq;
  return Reject::None;
}

namespace {

// Accel and Status of one sample record: OutOfRange for a code outside
// +-full scale (INT32_MIN = not available is fine) or a reserved status bit.
bool classical_record_ok(std::int32_t raw, std::uint8_t status) {
  if (raw != kNa32 && (raw > kClassicalMaxRaw || raw < -kClassicalMaxRaw)) return false;
  return (status & ~kClassicalStatusMask) == 0;
}

void classical_event(hal::InputEvent& out, hal::TimeNs t, hal::TimeSource src, std::int32_t raw, std::uint8_t status,
                     std::uint32_t seq) {
  // The classical member only (a batch decodes up to 11 of these per frame):
  // the trigger and readout members of a classical event are never read.
  out.kind = hal::InputEvent::Kind::Classical;
  out.classical = hal::ClassicalSample{
      t, raw == kNa32 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(raw) / 1e6, seq, status, src};
}

}  // namespace

Reject Decoder::decode_classical(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, hal::InputEvent& out) {
  if (f.dlc != 8 || is_fd(f)) return Reject::WrongDlc;
  if (frame_crc(f.id, f.data) != f.data[7]) return Reject::BadCrc;
  const std::int32_t raw = get_i32(f.data);
  const std::uint8_t status = f.data[6];
  if (!classical_record_ok(raw, status)) return Reject::OutOfRange;

  std::uint32_t seq = 0;
  const Reject r = accept_counter(static_cast<std::uint16_t>(get_u16(f.data + 4)), 1, seq);
  if (r != Reject::None) return r;
  if (raw == kNa32) ++counters_.not_available;
  classical_event(out, t, src, raw, status, seq);
  return Reject::None;
}

Reject Decoder::decode_batch(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, bool crc_checked,
                             hal::InputEvent (&out)[kMaxFrameEvents], int& count) {
  // The length must be an FD length that can hold a batch before anything is read.
  if (!is_fd(f) || f.dlc < batch_frame_length(1) || !is_fd_length(f.dlc)) return Reject::WrongDlc;
  const std::size_t len = f.dlc;
  if (!crc_checked && frame_crc(f.id, f.data, len - 1) != f.data[len - 1]) return Reject::BadCrc;
  const int n = f.data[2] & 0x0F;
  if (n < 1 || n > kMaxBatchSamples || (f.data[2] & 0xF0u) != 0 || f.data[3] != 0) return Reject::OutOfRange;
  if (len != batch_frame_length(n)) return Reject::WrongDlc;
  const std::size_t used = static_cast<std::size_t>(kBatchHeaderBytes + kBatchRecordBytes * n);
  for (std::size_t k = used; k + 1 < len; ++k) {
    if (f.data[k] != 0) return Reject::OutOfRange;  // padding is reserved
  }
  std::int32_t raw[kMaxBatchSamples];
  std::uint8_t status[kMaxBatchSamples];
  for (int i = 0; i < n; ++i) {
    const std::uint8_t* r = f.data + kBatchHeaderBytes + kBatchRecordBytes * i;
    raw[i] = get_i32(r);
    status[i] = r[4];
    if (!classical_record_ok(raw[i], status[i])) return Reject::OutOfRange;
  }
  std::uint32_t seq = 0;
  const Reject rc = accept_counter(static_cast<std::uint16_t>(get_u16(f.data)), n, seq);
  if (rc != Reject::None) return rc;

  const std::int64_t age_ns = static_cast<std::int64_t>(get_u16(f.data + 4)) * 1000;
  for (int i = 0; i < n; ++i) {
    const hal::TimeNs ti = earlier(t, age_ns + static_cast<std::int64_t>(n - 1 - i) * period_ns_);
    classical_event(out[i], ti, src, raw[i], status[i], seq + static_cast<std::uint32_t>(i));
    if (raw[i] == kNa32) ++counters_.not_available;
  }
  count = n;
  ++counters_.batch_frames;
  counters_.batch_samples += static_cast<std::uint64_t>(n);
  return Reject::None;
}

Reject Decoder::decode_readout(const CanFrame& f, int channel, hal::TimeNs t, std::uint32_t latest_trigger_seq,
                               hal::InputEvent& out) {
  if (f.dlc != 8 || is_fd(f)) return Reject::WrongDlc;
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
  return set_.add(f, ids_.status) && decode_status(set_.frames(), ids_, out);
}

}  // namespace qfusion::protocol
