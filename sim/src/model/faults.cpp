// The fault injector (faults.hpp): corrupts a Scenario's event stream.
#include "qfusion/sim/faults.hpp"

#include <limits>

#include "qfusion/core/dmath.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

constexpr std::uint64_t kFaultStreamBase = 100;  // derive_seed stream of fault i: 100 + i


hal::TimeNs to_ns(double s) { return static_cast<hal::TimeNs>(dm::round_half_away(s * 1e9)); }

}  // namespace

FaultInjector::FaultInjector(Scenario& scenario, std::span<const FaultSpec> faults)
    : sc_(scenario), faults_(faults.begin(), faults.end()), truth_ring_(kTruthRing) {
  const std::size_t n = faults_.size();
  activity_.assign(n, FaultActivity{});
  stuck_value_.assign(n, 0.0);
  stuck_set_.assign(n, false);
  const ScenarioConfig& c = sc_.config();
  for (std::size_t i = 0; i < n; ++i) rng_.emplace_back(derive_seed(c.seed, c.run_index, kFaultStreamBase + i));
  for (auto& t : truth_ring_) t.seq = std::numeric_limits<std::uint32_t>::max();
  // Spurious trigger edges: a Poisson process over the fault's window.
  const double run_s = static_cast<double>(sc_.t_end() - sc_.t_start()) * 1e-9;
  for (std::size_t i = 0; i < n; ++i) {
    const FaultSpec& f = faults_[i];
    if (f.kind != FaultKind::TriggerSpurious) continue;
    const double end = f.end_s() < run_s ? f.end_s() : run_s;
    double t = f.t_s;
    for (;;) {
      t += -dm::log(rng_[i].uniform_pos()) / f.rate;
      if (t > end) break;
      Queued q;
      q.at = sc_.t_start() + to_ns(t);
      q.ev.kind = hal::InputEvent::Kind::Trigger;
      q.ev.trigger.t = q.at;
      q.ev.trigger.seq = spurious_seq_++;
      q.ev.trigger.time_source = hal::TimeSource::Simulated;
      push_delayed(q);
      ++activity_[i].touched;
    }
  }
}

const ClassicalTruth* FaultInjector::truth_of(std::uint32_t seq) const {
  const ClassicalTruth& t = truth_ring_[seq % kTruthRing];
  return t.seq == seq ? &t : nullptr;
}

void FaultInjector::push_delayed(const Queued& q) {
  auto it = delayed_.end();
  while (it != delayed_.begin() && (it - 1)->at > q.at) --it;
  delayed_.insert(it, q);
}

bool FaultInjector::next(hal::InputEvent& out) {
  for (;;) {
    if (ready_.empty() && !source_done_) {
      pull();
      continue;
    }
    if (!ready_.empty()) {
      if (!delayed_.empty() && delayed_.front().at < ready_.front().at) {
        out = delayed_.front().ev;
        delayed_.pop_front();
      } else {
        out = ready_.front().ev;
        ready_.pop_front();
      }
      return true;
    }
    if (!delayed_.empty()) {
      out = delayed_.front().ev;
      delayed_.pop_front();
      return true;
    }
    return false;
  }
}

bool FaultInjector::pull() {
  hal::InputEvent ev{};
  if (!sc_.next(ev)) {
    source_done_ = true;
    if (have_held_) {
      ready_.push_back(held_);
      have_held_ = false;
    }
    return false;
  }
  const hal::TimeNs at = event_time(ev);
  const double t_rel = rel(at);
  switch (ev.kind) {
    case hal::InputEvent::Kind::Classical: classical(ev, at, t_rel); break;
    case hal::InputEvent::Kind::Trigger: trigger(ev, at, t_rel); break;
    case hal::InputEvent::Kind::Readout: readout(ev, at, t_rel); break;
  }
  return true;
}

void FaultInjector::stamp_backwards(hal::InputEvent& ev, double t_rel) {
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (f.kind != FaultKind::TimeBackwards || !f.active(t_rel)) continue;
    const hal::TimeNs back = to_ns(f.size);
    switch (ev.kind) {
      case hal::InputEvent::Kind::Classical: ev.classical.t -= back; break;
      case hal::InputEvent::Kind::Trigger: ev.trigger.t -= back; break;
      case hal::InputEvent::Kind::Readout: ev.readout.t_rx -= back; break;
    }
    ++activity_[i].touched;
  }
}

void FaultInjector::classical(hal::InputEvent& ev, hal::TimeNs at, double t_rel) {
  const ClassicalTruth& truth = sc_.last_classical();
  truth_ring_[truth.seq % kTruthRing] = truth;
  hal::ClassicalSample& s = ev.classical;
  bool drop = false, dup = false, swap = false;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    const bool on = f.active(t_rel);
    FaultActivity& act = activity_[i];
    switch (f.kind) {
      case FaultKind::ClassicalBiasStep:
        if (on) {
          s.accel += f.size;
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalScaleStep:
        if (on) {
          s.accel += f.size * truth.a;
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalStuck:
        if (on) {
          if (!stuck_set_[i]) stuck_value_[i] = s.accel;
          stuck_set_[i] = true;
          s.accel = stuck_value_[i];
          ++act.touched;
        } else {
          stuck_set_[i] = false;
        }
        break;
      case FaultKind::ClassicalSpike:
        if (on && hit(i)) {
          s.accel += rng_[i].uniform() < 0.5 ? f.size : -f.size;
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalSaturation:
        if (on && (s.accel > f.size || s.accel < -f.size)) {
          s.accel = s.accel > 0.0 ? f.size : -f.size;
          s.status = static_cast<std::uint8_t>(s.status | hal::classical_status::kSaturated);
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalLoss:
        if (on && hit(i)) {
          drop = true;
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalBurstLoss:
      case FaultKind::BusOff:
        if (on) {
          drop = true;
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalDuplicate:
        if (on && hit(i)) {
          dup = true;
          ++act.touched;
        }
        break;
      case FaultKind::ClassicalReorder:
        if (on && hit(i)) {
          swap = true;
          ++act.touched;
        }
        break;
      default: break;
    }
  }
  stamp_backwards(ev, t_rel);
  if (drop) return;
  Queued q{at, ev};
  if (swap && !have_held_) {
    held_ = q;
    have_held_ = true;
    return;
  }
  ready_.push_back(q);
  if (dup) ready_.push_back(q);
  if (have_held_) {
    held_.at = at;
    ready_.push_back(held_);
    have_held_ = false;
  }
}

void FaultInjector::trigger(hal::InputEvent& ev, hal::TimeNs at, double t_rel) {
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    if (!f.active(t_rel)) continue;
    if (f.kind == FaultKind::TriggerMissing && hit(i)) {
      ++activity_[i].touched;
      return;
    }
    if (f.kind == FaultKind::TriggerJitter) {
      const double u = 2.0 * rng_[i].uniform() - 1.0;
      ev.trigger.t += to_ns(u * f.size);
      ++activity_[i].touched;
    }
  }
  stamp_backwards(ev, t_rel);
  ready_.push_back(Queued{at, ev});
}

void FaultInjector::readout(hal::InputEvent& ev, hal::TimeNs at, double t_rel) {
  hal::ShotReadout& r = ev.readout;
  const core::AtomModel& model = sc_.atom_sensor().model(r.channel < core::kMaxChannels ? r.channel : 0);
  bool late = false;
  double delay = 0.0;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const FaultSpec& f = faults_[i];
    // The drifts have no end: they stay at their final value after the ramp.
    const bool drift = f.kind == FaultKind::ContrastDrift || f.kind == FaultKind::OffsetDrift;
    if (drift && t_rel >= f.t_s) {
      const double x = f.ramp(t_rel);
      if (f.kind == FaultKind::ContrastDrift) {
        const double c = 1.0 + (f.size - 1.0) * x;
        r.signal = model.offset() + c * (r.signal - model.offset());
      } else {
        r.signal += f.size * x;
      }
      ++activity_[i].touched;
      continue;
    }
    if (!f.active(t_rel)) continue;
    FaultActivity& act = activity_[i];
    switch (f.kind) {
      case FaultKind::ReadoutMissing:
        if (hit(i)) {
          ++act.touched;
          return;
        }
        break;
      case FaultKind::BusOff: ++act.touched; return;
      case FaultKind::ReadoutNan:
        if (hit(i)) {
          r.signal = std::numeric_limits<double>::quiet_NaN();
          ++act.touched;
        }
        break;
      case FaultKind::ReadoutRange:
        if (hit(i)) {
          r.signal = rng_[i].uniform() < 0.5 ? f.size : -f.size;
          ++act.touched;
        }
        break;
      case FaultKind::AtomCollapse: {
        // Fewer atoms: the projection noise of N' = size N on top of the
        // shot's own (variance (1 - y^2)(1/N' - 1/N) on the signal).
        const double n0 = r.atoms > 0.0 ? r.atoms : sc_.config().atom.atom.atoms_nominal;
        const double n1 = n0 * f.size;
        double y = r.signal;
        const double extra = (1.0 - y * y) * (1.0 / n1 - 1.0 / n0);
        if (extra > 0.0) y += dm::sqrt(extra) * rng_[i].gaussian();
        if (y > 1.0) y = 1.0;
        if (y < -1.0) y = -1.0;
        r.signal = y;
        r.atoms = dm::round_half_away(n1) < 1.0 ? 1.0 : dm::round_half_away(n1);
        ++act.touched;
        break;
      }
      case FaultKind::ContrastLoss:
        r.signal = model.offset() + f.size * (r.signal - model.offset());
        ++act.touched;
        break;
      case FaultKind::ReadoutLate:
        if (hit(i)) {
          late = true;
          delay += f.size;
          ++act.touched;
        }
        break;
      default: break;
    }
  }
  stamp_backwards(ev, t_rel);
  if (late) {
    const hal::TimeNs d = to_ns(delay);
    r.t_rx += d;
    push_delayed(Queued{at + d, ev});
    return;
  }
  ready_.push_back(Queued{at, ev});
}

}  // namespace qfusion::sim
