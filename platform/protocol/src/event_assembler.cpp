// Ordering and processing of received frames and GPIO edges (see the header).
#include "qfusion/protocol/event_assembler.hpp"

#include <limits>

#include "qfusion/core/dmath.hpp"

namespace qfusion::protocol {

hal::TimeNs quantise_can_time(hal::TimeNs t) {
  hal::TimeNs r = t % kCanTimeQuantumNs;
  if (r < 0) r += kCanTimeQuantumNs;
  return t - r;
}

int order_rank(const FrameIds& ids, bool is_edge, const CanFrame& f) {
  if (is_edge) return 1;
  return f.id == ids.classical ? 0 : 2;
}

EventAssembler::EventAssembler(const FrameIds& ids, const TriggerConfig& trigger)
    : ids_(ids), decoder_(ids), trig_(trigger), next_seq_(trigger.first_seq) {}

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

bool EventAssembler::push_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src) {
  Slot s{};
  s.is_edge = false;
  s.t = quantise_can_time(t);
  s.src = src;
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
  out = top.is_edge ? process_edge(top.edge) : process_frame(top.frame, top.t, top.src);
  return true;
}

bool EventAssembler::pop_all(AssembledItem& out) { return pop(std::numeric_limits<hal::TimeNs>::max(), out); }

AssembledItem EventAssembler::process_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src) {
  AssembledItem item{};
  item.kind = AssembledItem::Kind::Frame;
  item.t = quantise_can_time(t);
  item.src = src;
  item.frame = f;
  const std::uint32_t latest = have_trigger_ ? last_seq_ : trig_.first_seq;
  item.reject = decoder_.decode(f, item.t, src, latest, item.event);
  item.has_event = item.reject == Reject::None;
  ++frames_processed_;
  return item;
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
    const hal::TimeNs gap = e.t - last_trigger_t_;
    if (gap <= 0) {
      ++trig_c_.backwards;
      item.verdict = EdgeVerdict::Backwards;
      return item;
    }
    if (gap < trig_.min_cycle_ns) {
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
  ++trig_c_.accepted;
  item.edge.seq = last_seq_;
  item.verdict = EdgeVerdict::Trigger;
  item.has_event = true;
  item.event.kind = hal::InputEvent::Kind::Trigger;
  item.event.trigger.t = e.t;
  item.event.trigger.seq = last_seq_;
  item.event.trigger.time_source = e.src;
  return item;
}

}  // namespace qfusion::protocol
