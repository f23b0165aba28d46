// The qfusion CAN wire format: encoders and decoders for every frame, shared by
// the daemon, the simulator feeder, the replay tool and the tests. The full
// description (tables, CRC worked example, counter semantics) is in
// docs/can-protocol.md and the DBC in platform/dbc/qfusion.dbc; the summary
// here is normative for the code.
//
// General rules
//   * Classic CAN, DLC 8, for every frame except the classical batch frame
//     (CAN FD, below). Multi-byte signals little-endian (Intel byte order),
//     signed values two's complement.
//   * Byte 7 of every frame is a CRC-8 (SAE J1850) over the 4-byte
//     little-endian CAN id (the "data id", Linux convention: bit 31 = EFF flag
//     for 29-bit ids) followed by data bytes 0..6 (the batch frame: its last
//     byte, over the id and every byte before it). A frame sent on the wrong id
//     therefore fails the CRC even if its payload is intact. The format
//     (classic / FD) is part of each id's layout: the wrong one is WrongDlc.
//   * Every frame carries a rolling counter (see each layout).
//   * Reserved bits are sent as 0; a received input frame with a reserved bit
//     set is rejected (OutOfRange): another producer or protocol version.
//   * "Not available" codes: the most negative value of a signed signal
//     (int32 0x80000000, int24 0x800000) means "no valid value" and decodes to
//     NaN, which the engine handles (held sample / bad readout), rather than
//     being dropped at the frame level.
//
// Input frames
//   Classical sample, id FrameIds::classical (default 0x100):
//     bytes 0-3  Accel        int32  LSB 1e-6 m/s^2 (1 um/s^2); valid |raw| <= 2'000'000'000
//                                    (+-2000 m/s^2, core::kClassicalFullScale);
//                                    INT32_MIN = not available;
//                                    other |raw| > 2e9 rejected OutOfRange
//     bytes 4-5  SampleCounter uint16 sample counter mod 2^16 (the rolling counter)
//     byte  6    Status       bit0 saturated, bit1 self-test fail, bit2 over-temp
//                             (hal::classical_status), bits 3-7 reserved
//     byte  7    CRC
//   Classical batch, id FrameIds::classical_batch (default 0x101), CAN FD
//   (FDF set; BRS as the bus is configured), n = 1..kMaxBatchSamples samples:
//     bytes 0-1  SampleCounter uint16 counter of sample 0; sample i has counter + i
//     byte  2    bits 0-3 Count n (1..11), bits 4-7 reserved
//     byte  3    reserved (0)
//     bytes 4-5  LastSampleAge uint16 us from the last sample's instant to the
//                             frame's transmission (saturating at 65535)
//     bytes 6+5i..10+5i  record i (i = 0..n-1): Accel int32 (as the classical
//                             frame: LSB 1e-6 m/s^2, range, INT32_MIN = n/a),
//                             then Status (the classical frame's byte 6 bits)
//     zero padding up to the FD length
//     last byte  CRC over the data id and every byte before it
//   Length = the smallest FD length >= 7 + 5n (batch_frame_length(n)): 8
//   samples -> 47 bytes -> 48. Receive time of sample i of n:
//   t_rx - age - (n - 1 - i) * classical period (Decoder's classical_period_ns,
//   from engine.classical.rate_hz). Counters: the 16-bit counter runs on across
//   frames (and across classical frames, same stream); the first sample of a
//   batch is checked as a classical frame's counter, a batch that contains the
//   last accepted counter is a repeat. Any bad record rejects the whole frame.
//   Atom readout, id FrameIds::readout[ch] (defaults 0x110 channel 0, 0x111 channel 1):
//     bytes 0-2  Signal       int24  LSB 2^-22 (normalised S/N), range +-(2 - 2^-22);
//                                    0x800000 = not available
//     bytes 3-4  Atoms        uint16 LSB 1 atom, saturating at 65535 (= ">= 65535");
//                                    0 = not reported (the engine uses atoms_nominal)
//     byte  5    ShotCounter  uint8  shot counter mod 2^8 (counts trigger edges from 0)
//     byte  6    Channel      bits 0-1 channel index (must match the id's channel),
//                             bits 2-7 reserved
//     byte  7    CRC
//
// Output frames
//   Fused output, id FrameIds::fused (default 0x200), one per classical sample:
//     bytes 0-3  Accel        int32  LSB 1e-6 m/s^2, saturating to +-(2^31-1); INT32_MIN = NaN
//     bytes 4-5  bits 0-11    AccelSigma uint12 LSB 1e-6 m/s^2, saturating at 4095 (>= 4.095e-3)
//                bits 12-15   Counter    uint4  rolling frame counter (Encoder, +1 per frame)
//     byte  6    Flags        hal::fused_flags bits 0-7
//     byte  7    CRC
//   Status, id FrameIds::status (default 0x210), one set of kStatusFrames
//   frames per shot, multiplexed on byte 0 bits 0-1 (DBC "M", m0..m3), sent
//   m0, m1, m2, m3 in order. Byte 0 bits 2-7: StatusCounter uint6, rolling,
//   +1 per set, the same in the 4 frames of a set. Byte 7 CRC. Payload bytes 1-6:
//     m0 bytes 1-3 Fringe        int24  fringe number n (saturating)
//        byte  4   bits 0-3 Decision (hal::ShotDecision), bits 4-5 Branch (signed 2-bit:
//                  -1, 0, +1), bits 6-7 ChannelMask
//        byte  5   PWrong        uint8  -log10(p_wrong), LSB 0.25, saturating at 255
//                                       (p_wrong <= 10^-63.75, also p_wrong == 0)
//        byte  6   Margin        uint8  log-likelihood margin, LSB 0.5, 0..127.5 saturating
//     m1 bytes 1-4 Bias          int32  LSB 1e-9 m/s^2 (+-2.147 m/s^2, saturating)
//        bytes 5-6 ClassicalFaults uint16 mod 2^16: held_nonfinite + held_range +
//                  dropped_time + seq_gaps + time_gaps
//     m2 bytes 1-3 ScaleFactor   int24  LSB 1e-8 (+-0.0839, saturating)
//        bytes 4-6 BiasSigma     uint24 LSB 1e-9 m/s^2 (0..16.78e-3, saturating)
//     m3 bytes 1-2 HealthFlags   uint16 (health_flags bits below)
//        bytes 3-4 ShotsRejected uint16 mod 2^16: shots whose decision is not Accepted
//        byte  5   TriggerFaults uint8  mod 2^8: glitches + dropped_time + overflow
//        byte  6   ReadoutFaults uint8  mod 2^8: no_trigger + duplicate + bad_channel + late
#pragma once

#include <cstddef>
#include <cstdint>

#include "qfusion/core/counters.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::protocol {

// Linux can_id flag bits (same values as <linux/can.h>, without including it).
inline constexpr std::uint32_t kCanEffFlag = 0x80000000u;  // 29-bit id
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000u;  // remote request
inline constexpr std::uint32_t kCanErrFlag = 0x20000000u;  // error frame
inline constexpr std::uint32_t kCanSffMask = 0x000007FFu;
inline constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFu;

// Linux canfd_frame.flags bits (same values as <linux/can.h>). kCanFdFdf
// marks an FD frame here (the kernel tells FD frames by their size).
inline constexpr std::uint8_t kCanFdBrs = 0x01;  // bit rate switch (data phase at the data bit rate)
inline constexpr std::uint8_t kCanFdEsi = 0x02;  // error state indicator of the sender
inline constexpr std::uint8_t kCanFdFdf = 0x04;  // FD frame format
inline constexpr std::uint8_t kCanFdFlagsMask = 0x07;

inline constexpr std::uint8_t kCanMaxLen = 8;     // classic CAN payload
inline constexpr std::uint8_t kCanFdMaxLen = 64;  // CAN FD payload

// A classic or FD CAN frame. id uses the Linux convention: the 11- or 29-bit
// identifier, plus kCanEffFlag for 29-bit ids (and kCanRtrFlag/kCanErrFlag).
// dlc is the payload length in bytes (classic 0..8; FD 0..8, 12, 16, 20, 24,
// 32, 48, 64), not the 4-bit DLC code. Classic frames have flags == 0 and use
// data[0..7]; every byte at or beyond dlc is 0 in frames made here.
struct CanFrame {
  std::uint32_t id = 0;
  std::uint8_t dlc = 0;
  std::uint8_t data[kCanFdMaxLen] = {};
  std::uint8_t flags = 0;  // kCanFd* bits; 0 for a classic frame
};

inline constexpr bool is_fd(const CanFrame& f) { return (f.flags & kCanFdFdf) != 0; }

// True for the payload lengths an FD frame can have (0..8, 12, 16, 20, 24, 32, 48, 64).
bool is_fd_length(std::size_t len);
// The smallest FD length >= len; 0 when len > 64.
std::uint8_t fd_length_at_least(std::size_t len);

// The classical batch frame (layout above).
inline constexpr int kMaxBatchSamples = 11;
inline constexpr int kBatchHeaderBytes = 6;
inline constexpr int kBatchRecordBytes = 5;
// The FD length of a batch of n samples (smallest FD length >= 7 + 5n); 0 if
// n is outside 1..kMaxBatchSamples.
std::uint8_t batch_frame_length(int n);
// Most events one frame decodes into (a full batch frame).
inline constexpr int kMaxFrameEvents = kMaxBatchSamples;
// The default classical period (200 Hz) used to stamp batch samples.
inline constexpr std::int64_t kDefaultClassicalPeriodNs = 5'000'000;

// The classical period for a sample rate (round(1e9 / rate_hz)); the default
// for a rate that is not finite and > 0, at least 1 ns.
std::int64_t classical_period_ns(double rate_hz);

// The configurable frame ids (config keys can.ids.*).
struct FrameIds {
  std::uint32_t classical = 0x100;
  std::uint32_t classical_batch = 0x101;  // CAN FD, several classical samples
  std::uint32_t readout[2] = {0x110, 0x111};
  std::uint32_t fused = 0x200;
  std::uint32_t status = 0x210;
  std::uint32_t navigation = 0x220;  // output, nav_codec.hpp
  std::uint32_t nav_reset = 0x120;   // input command, nav_codec.hpp
  bool nav_reset_enabled = false;    // false: nav_reset frames are unknown ids (counted as refused)
};

// Why a received frame was not turned into an event. None = accepted.
enum class Reject : std::uint8_t {
  None = 0,
  UnknownId,    // id is not one of the input ids (also RTR / error frames)
  WrongDlc,     // length != 8 (batch: != batch_frame_length(n)), or classic / FD format wrong for the id
  BadCrc,       // CRC-8 over data id + bytes before the last does not match the last byte
  OutOfRange,   // value outside its valid range, reserved bit set, channel mismatch
  BadCounter,   // rolling counter repeated (or stale: behind the last accepted one)
  kCount
};
inline constexpr int kRejectCount = static_cast<int>(Reject::kCount);

const char* to_string(Reject r);

// Health flags carried in status m3 (HealthFlags). The Linux backend sets the
// CAN bus state bits from error frames; they describe the state at the time
// the status set was sent.
namespace health_flags {
inline constexpr std::uint16_t kCanErrorWarning = 1u << 0;  // controller error warning (or worse) now
inline constexpr std::uint16_t kCanErrorPassive = 1u << 1;  // controller error passive (or worse) now
inline constexpr std::uint16_t kCanBusOff = 1u << 2;        // controller bus-off now
inline constexpr std::uint16_t kCanRestarted = 1u << 3;     // controller restarted since the last status
inline constexpr std::uint16_t kCanRxOverflow = 1u << 4;    // socket receive queue dropped frames (SO_RXQ_OVFL)
inline constexpr std::uint16_t kGpioOverflow = 1u << 5;     // GPIO edge events lost (kernel queue full)
inline constexpr std::uint16_t kDecodeRejects = 1u << 6;    // input frames rejected since the last status
inline constexpr std::uint16_t kClockDegraded = 1u << 7;    // CAN stamps fell back to user-space time
inline constexpr std::uint16_t kRealtimeDegraded = 1u << 8; // SCHED_FIFO / mlockall / affinity not granted
inline constexpr std::uint16_t kLogOverflow = 1u << 9;      // log / recording queue dropped records
inline constexpr std::uint16_t kWatchdog = 1u << 10;        // loop watchdog expired (no input for too long)
inline constexpr std::uint16_t kEngineUnconfigured = 1u << 11;
}  // namespace health_flags

struct DecodeCounters {
  std::uint64_t frames = 0;                  // every frame passed to decode()
  std::uint64_t accepted = 0;                // frames turned into an event
  std::uint64_t rejected[kRejectCount] = {};  // by reason (index 0 unused)
  std::uint64_t classical_gaps = 0;          // missing classical sample counters (frames)
  std::uint64_t readout_gaps = 0;            // missing shot counters, per channel, summed (frames)
  std::uint64_t classical_resyncs = 0;       // counter re-synchronised after repeated stale frames
  std::uint64_t not_available = 0;           // accepted samples / readouts carrying a "not available" value
  std::uint64_t batch_frames = 0;            // accepted classical batch frames (also in accepted)
  std::uint64_t batch_samples = 0;           // samples they carried
  // Navigation origin reset commands (nav_codec.hpp): accepted, refused by
  // reason (also in rejected[]), and frames on the id while it is disabled
  // (rejected[] counts those as UnknownId).
  std::uint64_t nav_reset_accepted = 0;
  std::uint64_t nav_reset_refused[kRejectCount] = {};
  std::uint64_t nav_reset_disabled = 0;

  std::uint64_t rejected_total() const {
    std::uint64_t s = 0;
    for (auto v : rejected) s += v;
    return s;
  }
};

// Stateful, allocation-free decoder of the input frames. It unwraps the
// 16-bit classical counter to the 32-bit hal seq and counts gaps and repeats.
//
// Classical counter (classical and batch frames share it; a batch frame's
// counter is that of its first sample, and it then advances last by n - 1):
// a frame containing the last accepted counter is a repeat, rejected
// BadCounter (for one sample: d == 0). Otherwise d = (counter - last) mod 2^16:
// 1 <= d < 2^15: accepted, seq = last_seq + d, d - 1 samples
// counted in classical_gaps. d >= 2^15: stale (behind), rejected BadCounter;
// after kResyncAfter consecutive stale frames the decoder re-synchronises on
// the next one (seq = last_seq + d, counted in classical_resyncs) so a sensor
// restart cannot lock the stream out. The first frame sets seq = counter.
//
// Readout: seq is the trigger seq that equals the shot counter mod 2^8 and is
// nearest to latest_trigger_seq (ties: the earlier one; never below 0). Per
// channel: seq == last accepted seq is a repeat, seq < it is stale: both
// rejected BadCounter; seq > last + 1 counts seq - last - 1 in readout_gaps.
class Decoder {
 public:
  static constexpr int kResyncAfter = 4;

  // classical_period_ns: the sensor's sample period (1 / engine.classical.rate_hz),
  // used to stamp the samples of a batch frame; <= 0 means the default.
  explicit Decoder(const FrameIds& ids, std::int64_t classical_period_ns = kDefaultClassicalPeriodNs);

  // Turns one received frame into HAL events (t and src become the events'
  // receive time and time source): 1 event, or n classical samples of a batch
  // frame in counter order, stamped t - age - (n - 1 - i) * period. Returns
  // Reject::None and fills out[0..count-1] on success; otherwise `out` is
  // untouched, count is 0 and the reason is counted.
  // crc_checked: the caller has verified a batch frame's CRC (frame_crc
  // over its id and bytes 0 .. length - 2), which is then not repeated.
  Reject decode(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, std::uint32_t latest_trigger_seq,
                hal::InputEvent (&out)[kMaxFrameEvents], int& count, bool crc_checked = false);
  // The one-event form (classic frames): a batch frame is decoded in full but
  // only its first sample is returned -- use the form above wherever batch
  // frames can arrive.
  Reject decode(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, std::uint32_t latest_trigger_seq,
                hal::InputEvent& out);

  std::int64_t classical_period_ns() const { return period_ns_; }

  const DecodeCounters& counters() const { return counters_; }
  const FrameIds& ids() const { return ids_; }
  // True when the last decode() accepted a navigation reset command (no event).
  bool nav_reset() const { return nav_reset_; }
  void reset();

 private:
  Reject decode_classical(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, hal::InputEvent& out);
  Reject decode_batch(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, bool crc_checked,
                      hal::InputEvent (&out)[kMaxFrameEvents], int& count);
  // The counter rule for a frame carrying n consecutive counters from `counter`;
  // on success returns the seq of the first and advances the state.
  Reject accept_counter(std::uint16_t counter, int n, std::uint32_t& first_seq);
  Reject decode_readout(const CanFrame& f, int channel, hal::TimeNs t, std::uint32_t latest_trigger_seq,
                        hal::InputEvent& out);

  Reject decode_nav_reset(const CanFrame& f);

  FrameIds ids_;
  bool nav_reset_ = false;
  bool have_nav_reset_ = false;
  std::uint8_t last_nav_reset_counter_ = 0;
  std::int64_t period_ns_ = kDefaultClassicalPeriodNs;
  DecodeCounters counters_{};
  bool have_classical_ = false;
  std::uint16_t last_counter_ = 0;
  std::uint32_t last_classical_seq_ = 0;
  int stale_run_ = 0;
  bool have_readout_[2] = {false, false};
  std::uint32_t last_readout_seq_[2] = {0, 0};
};

// Encoder for all frames. Input frames take their counter from the event's
// seq (the sensor's own counter); output frames use rolling counters kept here.
// Values are rounded to the nearest LSB (half away from zero) and saturated.
class Encoder {
 public:
  explicit Encoder(const FrameIds& ids);

  CanFrame classical(const hal::ClassicalSample& s);
  // n (1..kMaxBatchSamples) consecutive samples as one FD batch frame (BRS
  // set): s[0].seq is sent as the counter (the others' seqs are implied:
  // s[0].seq + i), last_sample_age_us saturates at 65535. False (out
  // untouched) when n is out of range.
  bool classical_batch(const hal::ClassicalSample* s, int n, std::uint32_t last_sample_age_us, CanFrame& out);
  CanFrame readout(const hal::ShotReadout& r);
  CanFrame fused(const hal::FusedOutput& o);

  // Status is multiplexed over several frames (DBC multiplexing): writes up to
  // kStatusFrames frames (m0..m3), returns the count.
  static constexpr int kStatusFrames = 4;
  int status(const hal::ShotStatus& st, const core::EngineCounters& c, std::uint16_t health_flags,
             CanFrame out[kStatusFrames]);

  const FrameIds& ids() const { return ids_; }

 private:
  FrameIds ids_;
  std::uint8_t fused_counter_ = 0;   // 4 bits
  std::uint8_t status_counter_ = 0;  // 6 bits
};

// CRC-8 SAE J1850: polynomial 0x1D (x^8 + x^4 + x^3 + x^2 + 1), not
// reflected, register initialised to `init`, result XORed with 0xFF.
// crc8("123456789", 9, 0xFF) == 0x4B. Chaining: crc8(b, nb, crc8(a, na, 0xFF) ^ 0xFF)
// equals the CRC of a followed by b.
std::uint8_t crc8(const std::uint8_t* data, std::size_t n, std::uint8_t init = 0xFF);

// The frame CRC (byte 7): crc8 over the 4-byte little-endian id then data[0..6].
std::uint8_t frame_crc(std::uint32_t id, const std::uint8_t data[8]);
// The CRC over the id then data[0..n-1] (a batch frame: n = length - 1).
std::uint8_t frame_crc(std::uint32_t id, const std::uint8_t* data, std::size_t n);

// --- Readback of the output frames, for tests and HIL assertions ----------

// Fields present on the wire: accel, accel_sigma, flags; seq gets the 4-bit
// rolling counter; everything else is zero. False if the id, DLC or CRC is wrong.
bool decode_fused(const CanFrame& f, const FrameIds& ids, hal::FusedOutput& out);

// Everything a status set carries.
struct StatusReadback {
  std::uint8_t counter = 0;         // StatusCounter (6 bits)
  hal::ShotDecision decision = hal::ShotDecision::Accepted;
  std::int8_t branch = 0;
  std::uint8_t channel_mask = 0;
  std::int32_t fringe = 0;
  double p_wrong = 0.0;             // 10^-(PWrong/4); 0 when the code is 255
  double margin = 0.0;
  double bias = 0.0;
  double bias_sigma = 0.0;
  double scale_factor = 0.0;
  std::uint16_t health_flags = 0;
  std::uint16_t classical_faults = 0;
  std::uint16_t shots_rejected = 0;
  std::uint8_t trigger_faults = 0;
  std::uint8_t readout_faults = 0;
};

// Decodes one complete set: frames[0..3] must be m0..m3 with the same counter
// and valid CRCs, and m0 within its ranges (fringe +-8388607, a defined
// decision, branch -1/0/+1). False otherwise.
bool decode_status(const CanFrame frames[Encoder::kStatusFrames], const FrameIds& ids, StatusReadback& out);

// Collects one multiplexed set of N classic frames on one id (the status
// and the navigation sets): byte 0 holds the mux (bits 0-1) and the set's
// counter (bits 2-7), byte 7 the frame CRC. add() returns true when f
// completes m0..m(N-1) with one counter (then frames() holds them); a
// frame that breaks a started set (bad CRC, wrong mux, another counter,
// a new m0) drops it and counts one broken set.
template <int N>
class MuxSetCollector {
 public:
  bool add(const CanFrame& f, std::uint32_t id) {
    if (f.id != id || f.dlc != 8 || is_fd(f) || frame_crc(f.id, f.data) != f.data[7]) return drop();
    const int mux = f.data[0] & 0x03;
    if (mux == 0) {
      if (have_ > 0) ++broken_;
      parts_[0] = f;
      have_ = 1;
      return false;
    }
    if (have_ == 0 || mux != have_ || (f.data[0] >> 2) != (parts_[0].data[0] >> 2)) {
      if (have_ == 0) ++broken_;  // a later part without its m0 (drop() counts the others)
      return drop();
    }
    parts_[have_++] = f;
    if (have_ < N) return false;
    have_ = 0;
    return true;
  }
  const CanFrame* frames() const { return parts_; }
  void count_broken() { ++broken_; }
  std::uint64_t broken_sets() const { return broken_; }

 private:
  bool drop() {
    if (have_ > 0) ++broken_;
    have_ = 0;
    return false;
  }
  CanFrame parts_[N]{};
  int have_ = 0;  // frames of the current set collected (m0..m(have_-1))
  std::uint64_t broken_ = 0;
};

// Reassembles status sets from a frame stream (candump capture): push every
// status frame in order; returns true when the frame completes a set (m3 after
// m0..m2 with the same counter), with the set in `out`. Broken sets are
// dropped and counted.
class StatusAssembler {
 public:
  explicit StatusAssembler(const FrameIds& ids) : ids_(ids) {}
  bool push(const CanFrame& f, StatusReadback& out);
  std::uint64_t broken_sets() const { return set_.broken_sets(); }

 private:
  FrameIds ids_;
  MuxSetCollector<Encoder::kStatusFrames> set_;
};

}  // namespace qfusion::protocol
