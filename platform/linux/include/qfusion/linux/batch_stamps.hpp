// Receive-side stamps of CAN FD batch frames, made jitter-free before they
// reach the decoder (which stamps sample i of n at t - age - (n-1-i) * period).
//
// Why: a batch frame's samples are stamped from its own receive time, so a
// delay between the sensor's LastSampleAge and the kernel's receive stamp
// (a bus wait, a host stall) moves all n samples of that frame later; at
// 4 kHz with 8-sample frames any delay above one sample period (250 us) puts
// the next frame's first samples before this frame's last ones, and the
// engine drops them (classical_dropped_time) and widens its stamp-jitter
// estimate. Delays are never negative, so the least-delayed frames tell the
// sensor's timeline: with s = the last sample's counter (unwrapped) and
// o = (t - age) - s * period the frame's offset, the filter keeps
//   o_min = min(o_min + leak, o)      (leak: 200 ppm of the frame interval,
//                                      so a slower sensor clock is followed)
// and hands the decoder t' = o_min + s * period + age (<= t), guarded so
// that each frame's first sample is at least half a period after the
// previous frame's last one (while o_min falls to a new minimum, e.g. from a
// delayed first frame: 0.5 s for 30 ms at 4 kHz) and that t' increases from
// frame to frame (the assembler orders by it; a frame whose age fell by more
// than the frame interval would otherwise overtake its predecessor). Under
// a guard t' can exceed t. Frames whose
// counter jumps by more than 2^15, whose offset is over 1 s from o_min
// (a sensor restart), or that are not a well-formed batch frame (id, FD,
// length, n, CRC) re-anchor or pass unchanged. Deterministic,
// allocation-free. The recording holds t' (what the assembler saw), so a
// replay needs no filter.
#pragma once

#include <cstdint>

#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::linux_backend {

class BatchStampFilter {
 public:
  BatchStampFilter(std::uint32_t batch_id, std::int64_t period_ns) : id_(batch_id), period_(period_ns) {}

  // The stamp to give the decoder for frame f received at t.
  std::int64_t stamp(const protocol::CanFrame& f, std::int64_t t);
  // The same; crc_ok says whether this frame's CRC was checked and is good
  // (the decoder then need not check it again: 30 instructions a sample).
  std::int64_t stamp(const protocol::CanFrame& f, std::int64_t t, bool& crc_ok);

  std::uint64_t frames() const { return frames_; }
  std::uint64_t adjusted() const { return adjusted_; }   // frames given an earlier stamp
  std::uint64_t anchors() const { return anchors_; }     // (re-)anchorings
  std::int64_t max_shift_ns() const { return max_shift_; }

 private:
  std::uint32_t id_;
  std::int64_t period_;
  bool have_ = false;
  std::uint16_t last_counter_ = 0;  // the last sample's 16-bit counter
  std::int64_t seq_ = 0;            // ... unwrapped
  std::int64_t o_min_ = 0;
  std::int64_t last_inst_ = 0;      // the last frame's last instant, as handed out
  std::int64_t last_out_ = 0;       // the last frame's stamp, as handed out
  std::uint64_t frames_ = 0, adjusted_ = 0, anchors_ = 0;
  std::int64_t max_shift_ = 0;
};

}  // namespace qfusion::linux_backend
