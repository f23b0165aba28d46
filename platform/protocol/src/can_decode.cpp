// CAN frame decoder: input frames to events with their counters, and the
// readback of the output frames (layouts in can_codec.hpp).
#include "qfusion/protocol/can_codec.hpp"

#include <limits>

#include "can_bits.hpp"

namespace qfusion::protocol {

using namespace detail;  // the shared layout helpers (can_bits.hpp)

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
