// What qfusion-monitor shows, built from the daemon's output frames alone
// (fused and status frames, docs/can-protocol.md) through the protocol codec.
// Pure: frames and times in, state out; no I/O, no clock, no allocation after
// construction, so the tests drive it frame by frame.
#pragma once

#include <cstdint>

#include "qfusion/hal/events.hpp"
#include "qfusion/monitor/value_ring.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::monitor {

inline constexpr int kDecisionCount = static_cast<int>(hal::ShotDecision::kCount);
inline constexpr std::size_t kTraceLength = 512;  // fused samples kept for the trace
inline constexpr std::size_t kShotHistory = 8;    // last shots listed

struct TracePoint {
  std::int64_t t_ns = 0;
  double accel = 0.0;
};

struct MonitorCounts {
  std::uint64_t frames = 0;          // every frame passed to on_frame
  std::uint64_t fused = 0;           // fused frames decoded
  std::uint64_t status_frames = 0;   // status frames on the status id (any multiplexor)
  std::uint64_t status_sets = 0;     // complete status sets decoded
  std::uint64_t bad_fused = 0;       // on the fused id, but wrong length / CRC
  std::uint64_t bad_status = 0;      // on the status id, but wrong length / CRC
  std::uint64_t broken_sets = 0;     // status sets dropped (frame missing, out of order, out of range)
  std::uint64_t fused_gaps = 0;      // fused frames missing by the 4-bit rolling counter
  std::uint64_t other_ids = 0;       // frames on ids that are neither (ignored)
  std::uint64_t decisions[kDecisionCount] = {};  // status sets by fringe decision

  std::uint64_t bad_total() const { return bad_fused + bad_status + broken_sets; }
};

struct MonitorState {
  MonitorCounts counts{};
  bool have_fused = false;
  hal::FusedOutput last_fused{};      // accel, accel_sigma, flags, seq (4-bit counter)
  bool have_status = false;
  protocol::StatusReadback last_status{};  // bias, bias sigma, health, last decision ...
  ValueRing<TracePoint, kTraceLength> trace{};
  ValueRing<protocol::StatusReadback, kShotHistory> shots{};
  bool have_frame = false;
  std::int64_t last_frame_ns = 0;     // time of the newest accepted frame (source clock)
};

class MonitorModel {
 public:
  // stale_after_ns: no fused or status frame for this long -> stale().
  MonitorModel(const protocol::FrameIds& ids, std::int64_t stale_after_ns);

  // One received frame at time t_ns (the source's clock: log time for a
  // recording, CLOCK_MONOTONIC live).
  void on_frame(const protocol::CanFrame& f, std::int64_t t_ns);

  const MonitorState& state() const { return state_; }
  // Time since the last good frame at now_ns (0 before any frame; never negative).
  std::int64_t age_ns(std::int64_t now_ns) const;
  // True before any good frame, or when the last is older than stale_after_ns.
  bool stale(std::int64_t now_ns) const;
  std::int64_t stale_after_ns() const { return stale_after_ns_; }

 private:
  void on_fused(const protocol::CanFrame& f, std::int64_t t_ns);
  void on_status(const protocol::CanFrame& f, std::int64_t t_ns);
  void seen(std::int64_t t_ns);

  protocol::FrameIds ids_;
  std::int64_t stale_after_ns_;
  protocol::StatusAssembler assembler_;
  bool seen_m0_ = false;           // a set started: partial sets before it are the join, not errors
  bool in_broken_set_ = false;     // the current set is already counted broken
  MonitorState state_{};
};

}  // namespace qfusion::monitor
