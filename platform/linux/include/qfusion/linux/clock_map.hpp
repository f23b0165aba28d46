// Mapping of CLOCK_REALTIME stamps (SocketCAN receive timestamps) onto
// CLOCK_MONOTONIC (the time base of every HAL event and of GPIO edges).
//
// offset = REALTIME - MONOTONIC is estimated from bracketed reads
//     m1 = MONO, r = REAL, m2 = MONO,  offset_i = r - (m1 + m2) / 2,
// taking, of K tries, the one with the smallest gap m2 - m1 (its error is at
// most gap/2; a preemption between the reads only makes the gap larger).
// Both clocks run at the same NTP-disciplined rate, so the offset changes only
// when the realtime clock is stepped (settimeofday, NTP/PTP step, leap).
// update() re-estimates (the loop calls it from its 1 s watchdog):
//   |delta| <= step_threshold: measurement noise; the applied offset moves by
//       at most max_slew per update (mapped stamps never jump by noise),
//   |delta| >  step_threshold: a clock step; applied at once, counted.
// map() also sanity-checks each mapped stamp against the monotonic time read
// after the receive: a stamp in the future or older than max_age is refused
// (the caller then uses the user-space time, TimeSource::User) and a re-estimate
// is requested, so a step between two updates costs at most one stamp.
#pragma once

#include <cstdint>

#include "qfusion/hal/interfaces.hpp"

namespace qfusion::linux_backend {

using Ns = std::int64_t;

struct ClockPair {
  Ns mono_before = 0;
  Ns real = 0;
  Ns mono_after = 0;
  Ns gap() const { return mono_after - mono_before; }
  Ns offset() const { return real - (mono_before + (mono_after - mono_before) / 2); }
};

// Reads one bracketed pair (CLOCK_MONOTONIC, CLOCK_REALTIME, CLOCK_MONOTONIC).
ClockPair read_clock_pair();
Ns mono_now();
Ns real_now();

// The Linux backend's hal::Clock: CLOCK_MONOTONIC (the simulated backend's
// is sim::VirtualClock).
class MonotonicClock final : public hal::Clock {
 public:
  hal::TimeNs now() const override { return mono_now(); }
};

// The best (smallest-gap) of `tries` pairs.
ClockPair best_clock_pair(int tries);

struct ClockMapConfig {
  int tries = 16;                 // bracketed pairs per estimate
  Ns step_threshold = 1'000'000;  // 1 ms: larger changes are steps
  Ns max_slew = 20'000;           // 20 us per update for smaller changes
  Ns max_age = 2'000'000'000;     // a stamp older than 2 s is refused
  Ns max_future = 1'000'000;      // a stamp > 1 ms after the read-back time is refused
};

struct ClockMapStats {
  std::uint64_t updates = 0;
  std::uint64_t steps = 0;        // offset changes above step_threshold
  std::uint64_t refused = 0;      // stamps refused by the sanity check
  Ns last_gap = 0;                // gap of the last accepted pair [ns]
  Ns last_delta = 0;              // last measured offset change [ns]
};

class ClockMapper {
 public:
  explicit ClockMapper(const ClockMapConfig& cfg = {}) : cfg_(cfg) {}

  // First estimate (before the loop).
  void init();
  // Initialise / update from a given pair (tests drive this directly).
  void init_from(const ClockPair& p);
  void update_from(const ClockPair& p);
  // Re-estimate from the clocks.
  void update();

  // REALTIME stamp -> MONOTONIC. `mono_read` is CLOCK_MONOTONIC read after the
  // stamp was taken (after recvmsg). Returns false when the mapped stamp fails
  // the sanity check (the caller falls back to mono_read); out is then mono_read.
  bool map(Ns realtime_stamp, Ns mono_read, Ns& out);

  Ns offset() const { return offset_; }
  bool initialised() const { return init_; }
  bool update_requested() const { return want_update_; }
  const ClockMapStats& stats() const { return stats_; }
  const ClockMapConfig& config() const { return cfg_; }

 private:
  ClockMapConfig cfg_;
  Ns offset_ = 0;
  bool init_ = false;
  bool want_update_ = false;
  ClockMapStats stats_{};
};

}  // namespace qfusion::linux_backend
