// Trigger bookkeeping for the photodetector GPIO edges (pure logic, no I/O,
// so it is unit-tested on any kernel).
//
// Every rising edge is one interferometer cycle, except:
//   glitch   an edge closer than min_cycle to the previous accepted edge
//            (a double trigger, ringing): counted, not a new cycle; it is still
//            handed on (with the previous seq) so the engine's own glitch
//            counter sees it too.
//   missing  a gap above missing_factor (1.5) nominal cycles: round(gap/cycle)-1
//            cycles were missed; counted, and the seq jumps by as many so the
//            next trigger keeps the sensor's cycle numbering (its readout
//            carries that number).
#pragma once

#include <cstdint>

namespace qfusion::linux_backend {

struct TriggerTrackerConfig {
  std::int64_t cycle_ns = 1'000'000'000;     // nominal interferometer cycle
  std::int64_t min_cycle_ns = 200'000'000;   // closer edges are glitches
  double missing_factor = 1.5;               // gap > factor * cycle: triggers missed
  std::uint32_t first_seq = 0;               // seq of the first edge
};

struct TriggerCounters {
  std::uint64_t edges = 0;
  std::uint64_t accepted = 0;
  std::uint64_t glitches = 0;
  std::uint64_t missing = 0;        // cycles without an edge
  std::uint64_t gap_events = 0;     // gaps with at least one missing cycle
  std::uint64_t backwards = 0;      // edge not after the previous one
};

enum class EdgeVerdict : std::uint8_t { Trigger, Glitch, Backwards };

class TriggerTracker {
 public:
  explicit TriggerTracker(const TriggerTrackerConfig& cfg = {}) : cfg_(cfg), next_seq_(cfg.first_seq) {}

  // Classifies one edge at t (CLOCK_MONOTONIC ns) and writes the seq to hand on.
  EdgeVerdict on_edge(std::int64_t t, std::uint32_t& seq);

  // Seq of the last accepted trigger (for the readout decoder).
  std::uint32_t last_seq() const { return last_seq_; }
  bool have_trigger() const { return have_; }
  std::int64_t last_time() const { return last_t_; }
  const TriggerCounters& counters() const { return c_; }
  const TriggerTrackerConfig& config() const { return cfg_; }

 private:
  TriggerTrackerConfig cfg_;
  TriggerCounters c_{};
  bool have_ = false;
  std::int64_t last_t_ = 0;
  std::uint32_t last_seq_ = 0;
  std::uint32_t next_seq_ = 0;
};

}  // namespace qfusion::linux_backend
