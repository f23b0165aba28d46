#include "qfusion/core/classical_checks.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

double abs_d(double x) { return x < 0.0 ? -x : x; }

}  // namespace

ClassicalChecks::ClassicalChecks(const ClassicalConfig& cfg) : cfg_(cfg) {
  jump_span_ns_ = static_cast<hal::TimeNs>(
      dm::round_half_away(static_cast<double>(kStepConfirm + 2) / cfg_.rate_hz * 1e9));
}

bool ClassicalChecks::finite(double accel) { return dm::is_finite(accel); }

bool ClassicalChecks::in_range(double accel) const { return !(abs_d(accel) > cfg_.range); }

void ClassicalChecks::reset_runs() {
  jump_run_ = 0;
  same_run_ = 0;
}

bool ClassicalChecks::stuck(double accel) {
  const int n = cfg_.stuck_samples;
  if (n <= 0) return false;
  same_run_ = accel == last_raw_accel_ ? same_run_ + 1 : 0;
  return same_run_ + 1 >= n;
}

ClassicalVerdict ClassicalChecks::jump(const hal::ClassicalSample& s, double last_accel) {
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
  if (!(abs_d(s.accel - last_accel) > mj)) {
    jump_run_ = 0;
    return ClassicalVerdict::Clean;
  }
  // Away from the last good level: a spike, unless it holds (a step).
  jump_run_ = jump_run_ > 0 && abs_d(s.accel - jump_level_) <= mj ? jump_run_ + 1 : 1;
  jump_level_ = s.accel;
  if (jump_run_ < kStepConfirm) return ClassicalVerdict::Spike;
  jump_run_ = 0;
  return ClassicalVerdict::Step;
}

ClassicalVerdict ClassicalChecks::check(const hal::ClassicalSample& s, bool have_previous, double last_accel) {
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

void ClassicalChecks::settle(const hal::ClassicalSample& s, bool valid, bool spike_held) {
  last_raw_accel_ = s.accel;
  // The jump test compares with the last clean reading (a held spike keeps it).
  jump_ref_ok_ = valid || spike_held;
  if (valid) {
    jump_ref_t_ = s.t;
    jump_ref_seq_ = s.seq;
  }
}

}  // namespace qfusion::core
