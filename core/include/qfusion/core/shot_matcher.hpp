// Pairs shot triggers with their readouts by shot number: the open (pending)
// shots, the last few closed ones (so a readout after its shot closed is told
// apart as late or duplicate), the readout checks and the timeouts. Fixed
// capacity; the engine decides what a closed shot yields.
#pragma once

#include <array>
#include <cstdint>

#include "qfusion/core/classical_window.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::core {

struct PendingShot {
  bool used = false;
  hal::ShotTrigger trigger{};
  std::uint8_t readout_mask = 0;  // bit ch: channel ch's readout is here
  hal::ShotReadout readouts[kMaxChannels]{};
};

// Where a readout went (each maps to one readouts_* counter).
enum class ReadoutMatch : std::uint8_t {
  Matched,
  BadTime,     // time beyond +-kMaxAbsTimeNs: no accepted trigger is that far away
  NoTrigger,   // no open or recently closed shot with its number, or it
               // arrived before its shot's window ended
  BadChannel,  // channel beyond the configured channels
  Late,        // after max_readout_latency_s, or after its shot timed out
  Duplicate,   // second one for a channel, or for a shot already processed
};

class ShotMatcher {
 public:
  static constexpr int kMaxPending = 4;
  static constexpr int kClosedMemory = 4;

  ShotMatcher() = default;
  // Times in integer ns: the window 2T, the readout latency limit and the
  // timeout after which an incomplete shot is closed.
  ShotMatcher(int channels, hal::TimeNs two_T_ns, hal::TimeNs max_latency_ns, hal::TimeNs readout_timeout_ns);
  // A shot is complete once the classical samples reach this far past its
  // window's end (the prior's error terms look at the samples around it).
  void set_lookahead(hal::TimeNs ns) { cover_ns_ = two_T_ns_ + ns; }

  // A free slot for the trigger, or nullptr when all kMaxPending are open.
  PendingShot* open(const hal::ShotTrigger& trig);
  ReadoutMatch add_readout(const hal::ShotReadout& r);

  // The open shot with the earliest trigger (shots close in trigger order).
  PendingShot* oldest();
  // Every channel's readout is in and the classical samples cover its window.
  bool complete(const PendingShot& p, const ClassicalRing& ring) const;
  bool timed_out(const PendingShot& p, hal::TimeNs now) const;
  // Frees the slot and remembers the shot number: timed_out says whether a
  // readout still to come is late (true) or a duplicate (false).
  void close(PendingShot& p, bool timed_out);

  int pending_count() const { return pending_count_; }

 private:
  struct ClosedShot {
    bool used = false;
    std::uint32_t seq = 0;
    bool timed_out = false;
  };
  const ClosedShot* find_closed(std::uint32_t seq) const;

  int channels_ = 1;
  hal::TimeNs two_T_ns_ = 0;
  hal::TimeNs cover_ns_ = 0;  // classical cover a shot waits for past its trigger
  hal::TimeNs max_latency_ns_ = 0;
  hal::TimeNs readout_timeout_ns_ = 0;
  std::array<PendingShot, kMaxPending> pending_{};
  int pending_count_ = 0;
  std::array<ClosedShot, kClosedMemory> closed_{};
  int closed_next_ = 0;
};

}  // namespace qfusion::core
