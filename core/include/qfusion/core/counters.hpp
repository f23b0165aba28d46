// Every input the engine refuses or drops is counted by reason; the health
// level that summarises a fused output's flags.
#pragma once

#include <cstdint>

#include "qfusion/hal/events.hpp"

namespace qfusion::core {

struct EngineCounters {
  // Classical samples. received = accepted + held_* + dropped_time.
  std::uint64_t classical_received = 0;
  std::uint64_t classical_accepted = 0;
  std::uint64_t classical_held_nonfinite = 0;   // NaN/inf: previous value held
  std::uint64_t classical_held_range = 0;       // |a| > range: previous value held
  std::uint64_t classical_held_spike = 0;       // jump above classical.max_jump: previous value held
  std::uint64_t classical_held_stuck = 0;       // classical.stuck_samples identical readings: not used for shots
  std::uint64_t classical_dropped_time = 0;     // time not after the previous sample
  std::uint64_t classical_saturated = 0;        // sensor flag (also counted as accepted)
  std::uint64_t classical_seq_gaps = 0;         // missing sample counters
  std::uint64_t classical_time_gaps = 0;        // gap above classical.max_gap_s
  std::uint64_t classical_steps = 0;            // a jump that persisted: accepted as a new level

  // Triggers. received = accepted + glitches + dropped_time + overflow.
  std::uint64_t triggers_received = 0;
  std::uint64_t triggers_accepted = 0;
  std::uint64_t trigger_glitches = 0;           // closer than min_trigger_period_s
  std::uint64_t triggers_dropped_time = 0;      // time not after the previous trigger
  std::uint64_t triggers_overflow = 0;          // more pending shots than slots

  // Readouts. received = matched + no_trigger + duplicate + bad_channel + late.
  std::uint64_t readouts_received = 0;
  std::uint64_t readouts_matched = 0;
  std::uint64_t readouts_no_trigger = 0;
  std::uint64_t readouts_duplicate = 0;
  std::uint64_t readouts_bad_channel = 0;
  std::uint64_t readouts_late = 0;              // after max_readout_latency_s

  // Shots, by decision (each accepted trigger ends in exactly one).
  std::uint64_t shots[static_cast<int>(hal::ShotDecision::kCount)] = {};

  std::uint64_t events_unconfigured = 0;        // inputs ignored: invalid config

  // Fringe tracking re-initialised (resolver.reacquire_after).
  std::uint64_t fringe_reacquisitions = 0;
  // Shots that fitted a suspect prior (during a refusal streak): counted as
  // RejectedResidual too.
  std::uint64_t shots_suspect_prior = 0;
  // Shots whose signal was more than 5 sigma from the fringe estimate's
  // prediction (fringe_tracker.hpp): not used to update it.
  std::uint64_t fringe_outliers = 0;
  // Accepted shots that left the fringe estimate as it was because the
  // recent shots' phases were too alike (phase_diversity.hpp): a still
  // platform.
  std::uint64_t fringe_held_static = 0;
  // Shots whose classical window had already left the ring (a readout later
  // than ClassicalRing::kCapacity holds): counted as RejectedNoClassical too.
  std::uint64_t shots_window_evicted = 0;
  // Shots whose prior came from the window smoother (window_smoother.hpp)
  // rather than the interpolating prediction.
  std::uint64_t shots_window_smoothed = 0;

  std::uint64_t shots_total() const {
    std::uint64_t s = 0;
    for (auto v : shots) s += v;
    return s;
  }
  std::uint64_t shot_count(hal::ShotDecision d) const { return shots[static_cast<int>(d)]; }
};

const char* to_string(hal::ShotDecision d);

// Health level, a summary of the flags of a fused output (worst first wins):
//   Fault          the classical reading is held, saturated or missing;
//   ClassicalOnly  no quantum aiding (none accepted recently, or re-acquiring);
//   Degraded       bias not converged or a suspect classical reading;
//   Ok             otherwise.
// Estimator policy (what the flags mean for a user), so it lives here and
// not in the HAL, which only carries the flags.
enum class Health : std::uint8_t { Ok = 0, Degraded = 1, ClassicalOnly = 2, Fault = 3 };

constexpr Health health_of(std::uint16_t flags) {
  using namespace hal::fused_flags;
  if (flags & (kHeld | kClassicalSaturated | kClassicalGap)) return Health::Fault;
  if (flags & (kNoQuantumAiding | kReacquiring)) return Health::ClassicalOnly;
  if (!(flags & kBiasConverged) || (flags & kClassicalSuspect)) return Health::Degraded;
  return Health::Ok;
}

}  // namespace qfusion::core
