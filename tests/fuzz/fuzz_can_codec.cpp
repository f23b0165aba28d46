// Fuzz target: the CAN frame decoders (can_codec.hpp).
//
// Input: a sequence of 18-byte records, each one frame
//   [0]      selector: bits 0-2 pick the id (0 classical, 1 readout 0,
//            2 readout 1, 3 fused, 4 status, 5-7 the raw id below);
//            bit 3: reseal (replace byte 7 by the right CRC so the
//            decoders get past the CRC check); bit 4 (first record):
//            extended ids; bit 5: status framing (byte 0 = the next
//            mux/counter of a well-formed status sequence, before resealing)
//   [1..4]   raw id (LE), [5] DLC (any value), [6..13] data,
//   [14..17] latest trigger seq (LE) handed to Decoder::decode.
// Selector bit 6: a CAN FD record, 74 bytes: [18..73] are data bytes 8..63,
// selector 0 picks the batch id instead of the classical one, bit 7 sets BRS,
// bit 3 reseals the last byte (DLC 1..64) and bit 5 frames a batch (n from
// the length, reserved bytes and padding 0, the counter running on).
// Every frame goes through the stateful Decoder, decode_fused, the
// StatusAssembler and the NavAssembler (nav_codec.hpp); every four
// consecutive frames through decode_status. The navigation reset command is
// enabled (its id reached through the raw id).
//
// Promises checked (can_codec.hpp):
//   * a frame is accepted only with the input id, DLC 8, classic format and
//     a valid CRC; a batch frame only in FD format with its exact length, a
//     valid last-byte CRC and 1..11 samples with consecutive seqs, stamped
//     at or before the receive time;
//   * decoded values are in their documented range (NaN only for the
//     "not available" codes);
//   * round trip: for an accepted input frame, Encoder(decoded event) gives
//     back the same frame bit for bit; for fused and status frames, the
//     re-encoded frame equals the received one in every meaningful bit;
//   * a navigation reset is accepted only on its id, DLC 8, classic, valid
//     CRC, command 1, reserved bytes 0, with no event; a navigation set only
//     with its values in their documented ranges;
//   * counters: frames = accepted + rejected.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/nav_codec.hpp"

namespace {

using namespace qfusion;
using protocol::CanFrame;
using protocol::Encoder;
using protocol::FrameIds;

constexpr std::size_t kRecord = 18;
constexpr std::size_t kFdRecord = kRecord + 56;

std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

bool same_frame(const CanFrame& a, const CanFrame& b) {
  return a.id == b.id && a.dlc == b.dlc && std::memcmp(a.data, b.data, 8) == 0;
}

// The batch frame the encoder makes from the decoded samples equals the
// received one in every byte (BRS and ESI are the bus's, not the layout's).
void check_batch_round_trip(const FrameIds& ids, const CanFrame& f, const hal::InputEvent (&ev)[protocol::kMaxFrameEvents],
                            int n, hal::TimeNs t_rx) {
  QF_FUZZ_CHECK(protocol::is_fd(f) && f.dlc == protocol::batch_frame_length(n), "batch accepted with a wrong length");
  QF_FUZZ_CHECK(protocol::frame_crc(f.id, f.data, f.dlc - 1u) == f.data[f.dlc - 1], "batch accepted with a bad CRC");
  QF_FUZZ_CHECK((f.data[2] & 0x0F) == n, "batch event count differs from its Count field");
  hal::ClassicalSample s[protocol::kMaxBatchSamples];
  for (int i = 0; i < n; ++i) {
    QF_FUZZ_CHECK(ev[i].kind == hal::InputEvent::Kind::Classical, "batch event of another kind");
    const double a = ev[i].classical.accel;
    QF_FUZZ_CHECK(a != a || (a >= -2000.0 && a <= 2000.0), "batch accel out of range");
    QF_FUZZ_CHECK(ev[i].classical.t <= t_rx, "batch sample stamped after the frame");
    if (i > 0) {
      QF_FUZZ_CHECK(ev[i].classical.seq == ev[i - 1].classical.seq + 1u, "batch seqs not consecutive");
      QF_FUZZ_CHECK(ev[i].classical.t >= ev[i - 1].classical.t, "batch stamps out of order");
    }
    s[i] = ev[i].classical;
  }
  QF_FUZZ_CHECK((ev[0].classical.seq & 0xFFFFu) == (f.data[0] | (f.data[1] << 8)), "batch seq != counter");
  CanFrame back{};
  QF_FUZZ_CHECK(Encoder(ids).classical_batch(s, n, f.data[4] | (f.data[5] << 8), back), "batch did not re-encode");
  // Bytes beyond the length are no part of the frame (a caller may leave anything there).
  QF_FUZZ_CHECK(back.id == f.id && back.dlc == f.dlc && std::memcmp(back.data, f.data, f.dlc) == 0,
                "batch encode(decode(x)) != x");
}

FrameIds make_ids(bool extended) {
  FrameIds ids{};
  ids.nav_reset_enabled = true;
  if (extended) {
    ids.classical = 0x18FF0100u | protocol::kCanEffFlag;
    ids.readout[0] = 0x18FF0110u | protocol::kCanEffFlag;
    ids.readout[1] = 0x18FF0111u | protocol::kCanEffFlag;
    ids.fused = 0x18FF0200u | protocol::kCanEffFlag;
    ids.status = 0x18FF0210u | protocol::kCanEffFlag;
    ids.classical_batch = 0x18FF0101u | protocol::kCanEffFlag;
    ids.navigation = 0x18FF0220u | protocol::kCanEffFlag;
    ids.nav_reset = 0x18FF0120u | protocol::kCanEffFlag;
  }
  return ids;
}

void check_input_round_trip(const FrameIds& ids, const CanFrame& f, const hal::InputEvent& ev) {
  Encoder enc(ids);
  if (ev.kind == hal::InputEvent::Kind::Classical) {
    const double a = ev.classical.accel;
    QF_FUZZ_CHECK(a != a || (a >= -2000.0 && a <= 2000.0), "classical accel out of range");
    QF_FUZZ_CHECK((ev.classical.seq & 0xFFFFu) == (f.data[4] | (f.data[5] << 8)), "classical seq != counter");
    QF_FUZZ_CHECK(same_frame(enc.classical(ev.classical), f), "classical encode(decode(x)) != x");
  } else {
    QF_FUZZ_CHECK(ev.kind == hal::InputEvent::Kind::Readout, "decoded event of an unexpected kind");
    const hal::ShotReadout& r = ev.readout;
    QF_FUZZ_CHECK(r.channel < 2 && f.id == ids.readout[r.channel], "readout channel does not match the id");
    QF_FUZZ_CHECK((r.seq & 0xFFu) == f.data[5], "readout seq != shot counter mod 256");
    QF_FUZZ_CHECK(r.signal != r.signal || (r.signal > -2.0 && r.signal < 2.0), "readout signal out of range");
    QF_FUZZ_CHECK(r.atoms >= 0.0 && r.atoms <= 65535.0, "readout atoms out of range");
    QF_FUZZ_CHECK(same_frame(enc.readout(r), f), "readout encode(decode(x)) != x");
  }
}

void check_fused(const FrameIds& ids, const CanFrame& f) {
  hal::FusedOutput o;
  if (!protocol::decode_fused(f, ids, o)) return;
  QF_FUZZ_CHECK(f.id == ids.fused && f.dlc == 8 && !protocol::is_fd(f), "decode_fused accepted a wrong id, DLC or format");
  QF_FUZZ_CHECK(o.seq < 16, "fused counter above 4 bits");
  Encoder enc(ids);
  for (std::uint32_t i = 0; i < o.seq; ++i) (void)enc.fused(hal::FusedOutput{});  // step the rolling counter
  CanFrame back = enc.fused(o);
  // Flag bits the encoder does not carry are reserved: not meaningful.
  hal::FusedOutput all_flags;
  all_flags.flags = 0xFFFF;
  const std::uint8_t carried = Encoder(ids).fused(all_flags).data[6];
  CanFrame want = f;
  want.data[6] &= carried;
  want.data[7] = protocol::frame_crc(want.id, want.data);
  QF_FUZZ_CHECK(same_frame(back, want), "fused encode(decode(x)) != x in its meaningful bits");
}

void check_status(const FrameIds& ids, const CanFrame frames[4]) {
  protocol::StatusReadback rb;
  if (!protocol::decode_status(frames, ids, rb)) return;
  QF_FUZZ_CHECK(rb.counter < 64, "status counter above 6 bits");
  QF_FUZZ_CHECK(rb.p_wrong >= 0.0 && rb.p_wrong <= 1.0, "status p_wrong out of [0, 1]");
  QF_FUZZ_CHECK(rb.margin >= 0.0 && rb.margin <= 127.5, "status margin out of range");
  QF_FUZZ_CHECK(rb.bias_sigma >= 0.0 && rb.bias_sigma < 0.017, "status bias sigma out of range");
  QF_FUZZ_CHECK(rb.branch >= -1 && rb.branch <= 1, "status branch out of range");
  QF_FUZZ_CHECK(static_cast<int>(rb.decision) < static_cast<int>(hal::ShotDecision::kCount), "status decision undefined");
  QF_FUZZ_CHECK(rb.fringe >= -8388607 && rb.fringe <= 8388607, "status fringe out of range");

  // Rebuild the encoder's inputs from the readback and re-encode.
  hal::ShotStatus st;
  st.decision = rb.decision;
  st.branch = rb.branch;
  st.channel_mask = rb.channel_mask;
  st.fringe = rb.fringe;
  st.p_wrong = rb.p_wrong;
  st.margin = rb.margin;
  st.bias = rb.bias;
  st.bias_sigma = rb.bias_sigma;
  st.scale_factor = rb.scale_factor;
  core::EngineCounters c;
  c.classical_held_nonfinite = rb.classical_faults;
  c.shots[static_cast<int>(hal::ShotDecision::RejectedAmbiguous)] = rb.shots_rejected;
  c.trigger_glitches = rb.trigger_faults;
  c.readouts_no_trigger = rb.readout_faults;
  Encoder enc(ids);
  CanFrame back[4];
  for (std::uint32_t i = 0; i < rb.counter; ++i) (void)enc.status(hal::ShotStatus{}, core::EngineCounters{}, 0, back);
  (void)enc.status(st, c, rb.health_flags, back);

  // Every bit of an accepted set is meaningful: the re-encoded set is identical.
  for (int i = 0; i < 4; ++i) QF_FUZZ_CHECK(same_frame(back[i], frames[i]), "status encode(decode(x)) != x");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < kRecord) return 0;
  const FrameIds ids = make_ids((data[0] & 0x10u) != 0);
  protocol::Decoder dec(ids);
  protocol::StatusAssembler assembler(ids);
  protocol::NavAssembler nav_assembler(ids);
  CanFrame window[4]{};
  std::size_t n = 0;
  hal::TimeNs t = 0;
  std::uint32_t status_frames = 0;

  std::uint16_t batch_counter = 0;
  for (std::size_t off = 0; off + kRecord <= size; ++n) {
    const std::uint8_t* r = data + off;
    const bool fd = (r[0] & 0x40u) != 0;
    if (fd && off + kFdRecord > size) break;
    off += fd ? kFdRecord : kRecord;
    CanFrame f{};
    switch (r[0] & 0x07u) {
      case 0: f.id = fd ? ids.classical_batch : ids.classical; break;
      case 1: f.id = ids.readout[0]; break;
      case 2: f.id = ids.readout[1]; break;
      case 3: f.id = ids.fused; break;
      case 4: f.id = ids.status; break;
      default: f.id = le32(r + 1); break;
    }
    f.dlc = r[5];
    std::memcpy(f.data, r + 6, 8);
    if (fd) {
      std::memcpy(f.data + 8, r + kRecord, kFdRecord - kRecord);
      f.flags = static_cast<std::uint8_t>(protocol::kCanFdFdf | ((r[0] & 0x80u) != 0 ? protocol::kCanFdBrs : 0));
      if ((r[0] & 0x20u) != 0 && f.dlc <= protocol::kCanFdMaxLen) {
        // A well-formed batch header for this length: the most samples it holds.
        int bn = 0;
        for (int k = 1; k <= protocol::kMaxBatchSamples; ++k) {
          if (protocol::batch_frame_length(k) == f.dlc) bn = k;
        }
        if (bn > 0) {
          f.data[0] = static_cast<std::uint8_t>(batch_counter);
          f.data[1] = static_cast<std::uint8_t>(batch_counter >> 8);
          f.data[2] = static_cast<std::uint8_t>(bn);
          f.data[3] = 0;
          for (int k = protocol::kBatchHeaderBytes + protocol::kBatchRecordBytes * bn; k + 1 < f.dlc; ++k) f.data[k] = 0;
          batch_counter = static_cast<std::uint16_t>(batch_counter + bn);
        }
      }
      if ((r[0] & 0x08u) != 0 && f.dlc >= 1 && f.dlc <= protocol::kCanFdMaxLen) {
        f.data[f.dlc - 1] = protocol::frame_crc(f.id, f.data, f.dlc - 1u);
      }
    } else {
      if (r[0] & 0x20u) {
        f.data[0] = static_cast<std::uint8_t>((((status_frames / 4) & 0x3Fu) << 2) | (status_frames & 3u));
        ++status_frames;
      }
      if (r[0] & 0x08u) f.data[7] = protocol::frame_crc(f.id, f.data);
    }
    const std::uint32_t latest_trigger = le32(r + 14);

    hal::InputEvent evs[protocol::kMaxFrameEvents];
    evs[0].kind = hal::InputEvent::Kind::Trigger;  // a decoder never writes this kind
    evs[0].trigger.seq = 0xDEADBEEFu;
    t += 1000;
    int count = -1;
    const protocol::Reject why = dec.decode(f, t, hal::TimeSource::Kernel, latest_trigger, evs, count);
    const hal::InputEvent& ev = evs[0];
    QF_FUZZ_CHECK(static_cast<int>(why) < protocol::kRejectCount, "reject reason out of range");
    QF_FUZZ_CHECK(protocol::to_string(why)[0] != '\0', "reject reason without a name");
    QF_FUZZ_CHECK(!dec.nav_reset() || why == protocol::Reject::None, "a refused frame counted as a reset");
    if (why == protocol::Reject::None && f.id == ids.nav_reset) {
      QF_FUZZ_CHECK(dec.nav_reset() && count == 0, "an accepted navigation reset without the flag or with events");
      QF_FUZZ_CHECK(f.dlc == 8 && !protocol::is_fd(f) && protocol::frame_crc(f.id, f.data) == f.data[7] &&
                        f.data[0] == protocol::kNavResetCommand &&
                        (f.data[2] | f.data[3] | f.data[4] | f.data[5] | f.data[6]) == 0,
                    "accepted a malformed navigation reset");
    } else if (why == protocol::Reject::None) {
      QF_FUZZ_CHECK(count >= 1 && count <= protocol::kMaxFrameEvents, "accepted with no or too many events");
      if (f.id == ids.classical_batch) {
        check_batch_round_trip(ids, f, evs, count, t);
      } else {
        QF_FUZZ_CHECK(count == 1, "a one-event frame gave several events");
        QF_FUZZ_CHECK(f.dlc == 8 && !protocol::is_fd(f) && protocol::frame_crc(f.id, f.data) == f.data[7],
                      "accepted a bad DLC, format or CRC");
        QF_FUZZ_CHECK(f.id == ids.classical || f.id == ids.readout[0] || f.id == ids.readout[1],
                      "accepted a frame on a non-input id");
        check_input_round_trip(ids, f, ev);
      }
    } else {
      QF_FUZZ_CHECK(count == 0, "rejected frame with events");
      QF_FUZZ_CHECK(ev.kind == hal::InputEvent::Kind::Trigger && ev.trigger.seq == 0xDEADBEEFu,
                    "rejected frame modified the output event");
    }
    const protocol::DecodeCounters& c = dec.counters();
    QF_FUZZ_CHECK(c.frames == n + 1 && c.frames == c.accepted + c.rejected_total(), "decode counters do not add up");
    QF_FUZZ_CHECK(c.rejected[0] == 0, "rejected counted under 'none'");

    check_fused(ids, f);
    protocol::NavReadback nb;
    if (nav_assembler.push(f, nb)) {
      QF_FUZZ_CHECK(f.id == ids.navigation && nb.counter < 64 && (nb.flags & ~protocol::nav_flags::kMask) == 0,
                    "navigation set header out of range");
      QF_FUZZ_CHECK(nb.state.velocity_sigma >= 0.0 && nb.state.velocity_sigma <= 6.5535 &&
                        nb.state.position_sigma >= 0.0 && nb.state.position_sigma <= 655.35,
                    "navigation sigma out of range");
      QF_FUZZ_CHECK(std::isnan(nb.state.velocity) || std::fabs(nb.state.velocity) <= 838.8607,
                    "navigation velocity out of range");
      QF_FUZZ_CHECK(std::isnan(nb.state.position) || std::fabs(nb.state.position) <= 214748.3647,
                    "navigation position out of range");
      QF_FUZZ_CHECK(nb.state.seq <= 0xFFFFu && nb.state.resets <= 0xFFu, "navigation counters out of range");
    }
    protocol::StatusReadback rb;
    (void)assembler.push(f, rb);
    for (int i = 0; i < 3; ++i) window[i] = window[i + 1];
    window[3] = f;
    if (n >= 3) check_status(ids, window);
  }
  return 0;
}
