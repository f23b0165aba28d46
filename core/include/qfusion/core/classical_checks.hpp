// Plausibility checks on the classical accelerometer's readings, kept outside
// the filter (docs/faults.md): one method per test, and check() that runs
// them in the engine's order. The engine decides what a verdict does
// (counters, flags, holding the previous value, a bias step).
#pragma once

#include <cstdint>

#include "qfusion/core/config.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::core {

enum class ClassicalVerdict : std::uint8_t {
  Clean,       // usable as it is
  NonFinite,   // NaN or inf
  OutOfRange,  // |a| > classical.range
  Spike,       // more than max_jump from the last clean reading
  Step,        // such a jump that persisted kStepConfirm samples: a new level
  Stuck,       // the stuck_samples-th bit-identical reading in a row (or later)
};

class ClassicalChecks {
 public:
  static constexpr int kStepConfirm = 5;  // samples a new level must persist (spikes are shorter)

  ClassicalChecks() = default;
  explicit ClassicalChecks(const ClassicalConfig& cfg);

  // All tests on a reading, in order: finite, in range, then (only after a
  // previous sample and when not saturated) stuck and jump. last_accel is the
  // value the engine kept for the previous sample (held or not).
  ClassicalVerdict check(const hal::ClassicalSample& s, bool have_previous, double last_accel);
  // After the engine's decision: valid = the reading may resolve a fringe;
  // a held spike keeps the last clean reading as the jump reference.
  void settle(const hal::ClassicalSample& s, bool valid, bool spike_held);

  // The tests, one each.
  static bool finite(double accel);
  bool in_range(double accel) const;
  // Counts the run of readings identical to the previous raw one.
  bool stuck(double accel);
  // Spike or step against the last clean reading; None when it is too long
  // ago (by time or counter), not clean, or the test is off.
  ClassicalVerdict jump(const hal::ClassicalSample& s, double last_accel);
  // Forgets the runs (no history, or a clipped reading whose level says nothing).
  void reset_runs();

 private:
  ClassicalConfig cfg_{};
  hal::TimeNs jump_span_ns_ = 0;  // kStepConfirm + 2 sample periods: longest gap the jump test spans
  int jump_run_ = 0;              // samples away from the reference, near one another
  double jump_level_ = 0.0;       // the latest of them
  double last_raw_accel_ = 0.0;   // the previous reading as received
  bool jump_ref_ok_ = false;      // the previous reading is a clean reference
  hal::TimeNs jump_ref_t_ = 0;    // time and counter of the last clean reading
  std::uint32_t jump_ref_seq_ = 0;
  int same_run_ = 0;              // readings identical to the previous one
};

// Per-sample work: defined here so the engine's per-sample path inlines it.
namespace detail {
inline double abs_d(double x) { return x < 0.0 ? -x : x; }
}  // namespace detail

inline bool ClassicalChecks::finite(double accel) { return dm::is_finite(accel); }

inline bool ClassicalChecks::in_range(double accel) const { return !(detail::abs_d(accel) > cfg_.range); }

inline void ClassicalChecks::reset_runs() {
  jump_run_ = 0;
  same_run_ = 0;
}

inline bool ClassicalChecks::stuck(double accel) {
  const int n = cfg_.stuck_samples;
  if (n <= 0) return false;
  same_run_ = accel == last_raw_accel_ ? same_run_ + 1 : 0;
  return same_run_ + 1 >= n;
}

inline ClassicalVerdict ClassicalChecks::jump(const hal::ClassicalSample& s, double last_accel) {
  const double mj = cfg_.max_jump;
  // Long after the last clean reading, or after one that was not clean
  // (saturated, stuck, held), the signal may have moved anywhere: no jump
  // test. Within a few sample periods (by time stamp and by sample counter:
  // either may lie) it cannot move by max_jump.
  const std::uint32_t since = s.seq - jump_ref_seq_;
  if (!(mj > 0.0) || !jump_ref_ok_ || s.t - jump_ref_t_ > jump_span_ns_ ||
      since > static_cast<std::uint32_t>(kStepConfirm + 2)) {
    jump_run_ = 0;
    return ClassicalVerdict::Clean;
  }
  if (!(detail::abs_d(s.accel - last_accel) > mj)) {
    jump_run_ = 0;
    return ClassicalVerdict::Clean;
  }
  // Away from the last good level: a spike, unless it holds (a step).
  jump_run_ = jump_run_ > 0 && detail::abs_d(s.accel - jump_level_) <= mj ? jump_run_ + 1 : 1;
  jump_level_ = s.accel;
  if (jump_run_ < kStepConfirm) return ClassicalVerdict::Spike;
  jump_run_ = 0;
  return ClassicalVerdict::Step;
}

inline ClassicalVerdict ClassicalChecks::check(const hal::ClassicalSample& s, bool have_previous, double last_accel) {
  if (!finite(s.accel)) return ClassicalVerdict::NonFinite;
  if (!in_range(s.accel)) return ClassicalVerdict::OutOfRange;
  // A clipped reading is flagged as such (by the engine); its level says nothing.
  if (!have_previous || (s.status & hal::classical_status::kSaturated)) {
    reset_runs();
    return ClassicalVerdict::Clean;
  }
  if (stuck(s.accel)) return ClassicalVerdict::Stuck;
  return jump(s, last_accel);
}

inline void ClassicalChecks::settle(const hal::ClassicalSample& s, bool valid, bool spike_held) {
  last_raw_accel_ = s.accel;
  // The jump test compares with the last clean reading (a held spike keeps it).
  jump_ref_ok_ = valid || spike_held;
  if (valid) {
    jump_ref_t_ = s.t;
    jump_ref_seq_ = s.seq;
  }
}

}  // namespace qfusion::core
