// Ordering and processing of received frames and GPIO edges (see the header).
#include "qfusion/protocol/event_assembler.hpp"

#include <limits>

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/limits.hpp"

namespace qfusion::protocol {
namespace {

// Stamps beyond core::kMaxAbsTimeNs (146 years) take no part in the time
// match, so a difference of two never overflows (hostile logs).
bool match_time_ok(hal::TimeNs t) { return core::time_in_range(t); }

}  // namespace

hal::TimeNs quantise_can_time(hal::TimeNs t) {
  const hal::TimeNs r = t % kCanTimeQuantumNs;  // in (-quantum, quantum), the sign of t
  if (r >= 0) return t - r;
  // Negative t: the floor is t - r - quantum, except within one quantum of
  // INT64_MIN (hostile stamps), where it is not representable and the lowest
  // representable multiple, t - r, is taken instead.
  const hal::TimeNs up = t - r;  // no overflow: r < 0 moves t towards zero
  return up < std::numeric_limits<hal::TimeNs>::min() + kCanTimeQuantumNs ? up : up - kCanTimeQuantumNs;
}

int order_rank(const FrameIds& ids, bool is_edge, const CanFrame& f) {
  if (is_edge) return 1;
  return f.id == ids.classical || f.id == ids.classical_batch ? 0 : 2;
}

EventAssembler::EventAssembler(const FrameIds& ids, const TriggerConfig& trigger, std::int64_t classical_period_ns)
    : ids_(ids), decoder_(ids, classical_period_ns), trig_(trigger), next_seq_(trigger.first_seq) {}

bool EventAssembler::before(const Slot& a, const Slot& b) {
  if (a.t != b.t) return a.t < b.t;
  if (a.rank != b.rank) return a.rank < b.rank;
  return a.arrival < b.arrival;
}

bool EventAssembler::insert(const Slot& s) {
  if (count_ >= kCapacity) {
    ++overflows_;
    return false;
  }
  std::size_t i = count_++;
  heap_[i] = s;
  while (i > 0) {
    const std::size_t p = (i - 1) / 2;
    if (!before(heap_[i], heap_[p])) break;
    const Slot tmp = heap_[i];
    heap_[i] = heap_[p];
    heap_[p] = tmp;
    i = p;
  }
  return true;
}

bool EventAssembler::push_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, bool crc_checked) {
  Slot s{};
  s.is_edge = false;
  s.t = quantise_can_time(t);
  s.src = src;
  s.crc_checked = crc_checked;
  s.frame = f;
  s.rank = static_cast<std::uint8_t>(order_rank(ids_, false, f));
  s.arrival = arrival_;
  if (!insert(s)) return false;
  ++arrival_;
  return true;
}

bool EventAssembler::push_edge(const GpioEdge& e) {
  Slot s{};
  s.is_edge = true;
  s.t = e.t;
  s.src = e.src;
  s.edge = e;
  s.rank = 1;
  s.arrival = arrival_;
  if (!insert(s)) return false;
  ++arrival_;
  return true;
}

bool EventAssembler::pop(hal::TimeNs watermark, AssembledItem& out) {
  if (count_ == 0 || heap_[0].t > watermark) return false;
  const Slot top = heap_[0];
  heap_[0] = heap_[--count_];
  std::size_t i = 0;
  for (;;) {
    const std::size_t l = 2 * i + 1;
    const std::size_t r = l + 1;
    std::size_t m = i;
    if (l < count_ && before(heap_[l], heap_[m])) m = l;
    if (r < count_ && before(heap_[r], heap_[m])) m = r;
    if (m == i) break;
    const Slot tmp = heap_[i];
    heap_[i] = heap_[m];
    heap_[m] = tmp;
    i = m;
  }
  if (top.is_edge) out = process_edge(top.edge);
  else process_frame(top.frame, top.t, top.src, out, top.crc_checked);
  return true;
}

bool EventAssembler::pop_all(AssembledItem& out) { return pop(std::numeric_limits<hal::TimeNs>::max(), out); }

AssembledItem EventAssembler::process_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src) {
  AssembledItem item{};
  process_frame(f, t, src, item);
  return item;
}

// In place, and only what a frame item uses: value-initialising the item and
// a local event array per frame (~2.4 KB of zeroes) was most of this
// function's cost at 4 kHz. Every field a fresh item would hold is set,
// except more[] beyond event_count, which no reader touches (event_at).
void EventAssembler::process_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, AssembledItem& item,
                                   bool crc_checked) {
  item.kind = AssembledItem::Kind::Frame;
  item.t = quantise_can_time(t);
  item.src = src;
  item.frame = f;
  item.edge = GpioEdge{};
  item.verdict = EdgeVerdict::Ignored;
  // The counter is expanded near the latest trigger in the sensor's numbering.
  const std::uint32_t latest = (have_trigger_ ? last_seq_ : trig_.first_seq) + offset_;
  int n = 0;
  item.reject = decoder_.decode(f, item.t, src, latest, ev_, n, crc_checked);
  item.nav_reset = decoder_.nav_reset();
  if (item.reject == Reject::None && n > 0 && ev_[0].kind == hal::InputEvent::Kind::Readout &&
      !resync_readout(ev_[0].readout)) {
    n = 0;  // withheld
  }
  item.event = n > 0 ? ev_[0] : hal::InputEvent{};
  for (int i = 1; i < n; ++i) item.more[i - 1] = ev_[i];
  item.event_count = static_cast<std::uint8_t>(n);
  item.has_event = n > 0;
  ++frames_processed_;
}

bool EventAssembler::time_partner(hal::TimeNs t_rx, std::uint32_t& seq, hal::TimeNs& lag_out) const {
  // Newest first. The ring holds every trigger in the window unless it is full
  // and its oldest entry is still inside (then more may be: ambiguous).
  if (!match_time_ok(t_rx)) return false;
  int found = 0;
  hal::TimeNs best = 0;
  for (std::size_t k = 0; k < recent_count_; ++k) {
    const RecentTrigger& r = recent_[(recent_next_ + kRecentTriggers - 1 - k) % kRecentTriggers];
    if (!match_time_ok(r.t)) return false;
    const hal::TimeNs lag = t_rx - r.t;
    if (lag > trig_.readout_max_ns) break;  // older ones are further out
    if (k + 1 == kRecentTriggers) return false;
    if (lag < trig_.readout_min_ns) continue;
    // Several in the window: the one at the readout delay last seen wins.
    const hal::TimeNs dev = have_lag_ ? (lag > lag_ns_ ? lag - lag_ns_ : lag_ns_ - lag) : 0;
    if (found == 0 || dev < best) {
      best = dev;
      seq = r.seq;
      lag_out = lag;
    }
    ++found;
  }
  return found == 1 || (found > 1 && have_lag_);
}

bool EventAssembler::resync_readout(hal::ShotReadout& r) {
  std::uint32_t partner = 0;
  hal::TimeNs lag = 0;
  if (trig_.readout_max_ns > 0 && trig_.resync_after > 0 && time_partner(r.t_rx, partner, lag)) {
    if (r.seq - offset_ != partner) {
      ++trig_c_.readout_mismatches;
      const std::uint32_t cand = r.seq - partner;
      if (mismatch_run_ == 0 || cand != cand_offset_) {
        mismatch_run_ = 1;
        cand_offset_ = cand;
        cand_partner_ = partner;
      } else if (partner != cand_partner_) {  // the other channel of a shot counts once
        ++mismatch_run_;
        cand_partner_ = partner;
      }
      if (mismatch_run_ < trig_.resync_after) {
        // Its counter names another trigger than its time does: given to
        // the engine it could only be unpaired or, worse, paired wrongly.
        ++trig_c_.readouts_withheld;
        return false;
      }
      offset_ = cand;
      ++trig_c_.resyncs;
    }
    mismatch_run_ = 0;
    have_lag_ = true;
    lag_ns_ = lag;
  }
  r.seq -= offset_;
  return true;
}

AssembledItem EventAssembler::process_edge(const GpioEdge& e) {
  AssembledItem item{};
  item.kind = AssembledItem::Kind::Edge;
  item.t = e.t;
  item.src = e.src;
  item.edge = e;
  item.edge.has_frames_before = true;
  item.edge.frames_before = frames_processed_;
  if (e.type == EdgeType::Health) return item;  // not an edge: nothing to do
  item.edge.seq = last_seq_;
  if (e.type != EdgeType::Rising) {
    ++trig_c_.falling;
    item.verdict = EdgeVerdict::Ignored;
    return item;
  }
  ++trig_c_.edges;
  if (have_trigger_) {
    if (e.t <= last_trigger_t_) {
      ++trig_c_.backwards;
      item.verdict = EdgeVerdict::Backwards;
      return item;
    }
    // Unsigned: the difference of any two int64 stamps fits (hostile logs).
    const std::uint64_t gap = static_cast<std::uint64_t>(e.t) - static_cast<std::uint64_t>(last_trigger_t_);
    if (trig_.min_cycle_ns > 0 && gap < static_cast<std::uint64_t>(trig_.min_cycle_ns)) {
      ++trig_c_.glitches;
      item.verdict = EdgeVerdict::Glitch;
      return item;
    }
    if (trig_.cycle_ns > 0) {
      const double cycles = static_cast<double>(gap) / static_cast<double>(trig_.cycle_ns);
      if (cycles > trig_.missing_factor) {
        const double r = core::dm::round_half_away(cycles);
        const auto missed = r >= 4294967295.0 ? 0xFFFFFFFEu : static_cast<std::uint32_t>(r) - 1u;
        if (missed > 0) {
          trig_c_.missing += missed;
          ++trig_c_.gap_events;
          next_seq_ += missed;
        }
      }
    }
  }
  have_trigger_ = true;
  last_trigger_t_ = e.t;
  last_seq_ = next_seq_++;
  recent_[recent_next_] = RecentTrigger{e.t, last_seq_};
  recent_next_ = (recent_next_ + 1) % kRecentTriggers;
  if (recent_count_ < kRecentTriggers) ++recent_count_;
  ++trig_c_.accepted;
  item.edge.seq = last_seq_;
  item.verdict = EdgeVerdict::Trigger;
  item.has_event = true;
  item.event_count = 1;
  item.event.kind = hal::InputEvent::Kind::Trigger;
  item.event.trigger.t = e.t;
  item.event.trigger.seq = last_seq_;
  item.event.trigger.time_source = e.src;
  return item;
}

}  // namespace qfusion::protocol
