#include "qfusion/linux/trigger_tracker.hpp"

#include <cmath>

namespace qfusion::linux_backend {

EdgeVerdict TriggerTracker::on_edge(std::int64_t t, std::uint32_t& seq) {
  c_.edges++;
  if (!have_) {
    have_ = true;
    last_t_ = t;
    last_seq_ = next_seq_++;
    c_.accepted++;
    seq = last_seq_;
    return EdgeVerdict::Trigger;
  }
  const std::int64_t gap = t - last_t_;
  if (gap <= 0) {
    c_.backwards++;
    seq = last_seq_;
    return EdgeVerdict::Backwards;
  }
  if (gap < cfg_.min_cycle_ns) {
    c_.glitches++;
    seq = last_seq_;
    return EdgeVerdict::Glitch;
  }
  const double cycles = static_cast<double>(gap) / static_cast<double>(cfg_.cycle_ns);
  if (cycles > cfg_.missing_factor) {
    const auto missed = static_cast<std::uint32_t>(std::lround(cycles)) - 1u;
    if (missed > 0) {
      c_.missing += missed;
      c_.gap_events++;
      next_seq_ += missed;
    }
  }
  last_t_ = t;
  last_seq_ = next_seq_++;
  c_.accepted++;
  seq = last_seq_;
  return EdgeVerdict::Trigger;
}

}  // namespace qfusion::linux_backend
