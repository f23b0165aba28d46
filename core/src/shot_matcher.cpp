#include "qfusion/core/shot_matcher.hpp"

#include "qfusion/core/limits.hpp"

namespace qfusion::core {

ShotMatcher::ShotMatcher(int channels, hal::TimeNs two_T_ns, hal::TimeNs max_latency_ns,
                         hal::TimeNs readout_timeout_ns)
    : channels_(channels),
      two_T_ns_(two_T_ns),
      cover_ns_(two_T_ns),
      max_latency_ns_(max_latency_ns),
      readout_timeout_ns_(readout_timeout_ns) {}

PendingShot* ShotMatcher::open(const hal::ShotTrigger& trig) {
  for (auto& p : pending_) {
    if (p.used) continue;
    p = PendingShot{};
    p.used = true;
    p.trigger = trig;
    ++pending_count_;
    return &p;
  }
  return nullptr;
}

ReadoutMatch ShotMatcher::add_readout(const hal::ShotReadout& r) {
  if (!time_in_range(r.t_rx)) return ReadoutMatch::BadTime;
  if (r.channel >= channels_) return ReadoutMatch::BadChannel;
  PendingShot* shot = nullptr;
  for (auto& p : pending_) {
    if (p.used && p.trigger.seq == r.seq) {
      shot = &p;
      break;
    }
  }
  if (shot == nullptr) {
    const ClosedShot* closed = find_closed(r.seq);
    if (closed == nullptr) return ReadoutMatch::NoTrigger;
    return closed->timed_out ? ReadoutMatch::Late : ReadoutMatch::Duplicate;
  }
  if (r.t_rx < shot->trigger.t + two_T_ns_) return ReadoutMatch::NoTrigger;  // before its shot ended
  if (r.t_rx - shot->trigger.t > max_latency_ns_) return ReadoutMatch::Late;
  if (shot->readout_mask & (1u << r.channel)) return ReadoutMatch::Duplicate;
  shot->readouts[r.channel] = r;
  shot->readout_mask = static_cast<std::uint8_t>(shot->readout_mask | (1u << r.channel));
  return ReadoutMatch::Matched;
}

PendingShot* ShotMatcher::oldest() {
  PendingShot* oldest = nullptr;
  for (auto& p : pending_) {
    if (p.used && (oldest == nullptr || p.trigger.t < oldest->trigger.t)) oldest = &p;
  }
  return oldest;
}

bool ShotMatcher::complete(const PendingShot& p, const ClassicalRing& ring) const {
  const auto all = static_cast<std::uint8_t>((1u << channels_) - 1u);
  return p.readout_mask == all && ring.size() > 0 && ring.newest().t >= p.trigger.t + cover_ns_;
}

bool ShotMatcher::timed_out(const PendingShot& p, hal::TimeNs now) const {
  return now - p.trigger.t > readout_timeout_ns_;
}

void ShotMatcher::close(PendingShot& p, bool timed_out) {
  closed_[static_cast<std::size_t>(closed_next_)] = ClosedShot{true, p.trigger.seq, timed_out};
  closed_next_ = (closed_next_ + 1) % kClosedMemory;
  p.used = false;
  --pending_count_;
}

const ShotMatcher::ClosedShot* ShotMatcher::find_closed(std::uint32_t seq) const {
  for (const auto& c : closed_) {
    if (c.used && c.seq == seq) return &c;
  }
  return nullptr;
}

}  // namespace qfusion::core
