#include "qfusion/protocol/wire_feed.hpp"

namespace qfusion::protocol {

WireItem to_wire(const hal::InputEvent& ev, Encoder& enc, const char* chip, std::uint32_t line) {
  WireItem w{};
  w.source = ev;
  switch (ev.kind) {
    case hal::InputEvent::Kind::Classical:
      w.t = ev.classical.t;
      w.frame = enc.classical(ev.classical);
      break;
    case hal::InputEvent::Kind::Readout:
      w.t = ev.readout.t_rx;
      w.frame = enc.readout(ev.readout);
      break;
    case hal::InputEvent::Kind::Trigger:
      w.is_edge = true;
      w.t = ev.trigger.t;
      w.edge.t = ev.trigger.t;
      w.edge.seq = ev.trigger.seq;
      w.edge.line = line;
      w.edge.type = EdgeType::Rising;
      w.edge.src = hal::TimeSource::Kernel;
      set_chip(w.edge, chip);
      break;
  }
  return w;
}

WireFeed::WireFeed(hal::EventSource& src, const FrameIds& ids, const char* chip, std::uint32_t line,
                   const WireOptions& opt)
    : src_(src), enc_(ids), line_(line), opt_(opt) {
  GpioEdge tmp{};
  set_chip(tmp, chip);
  for (std::size_t i = 0; i < sizeof chip_; ++i) chip_[i] = tmp.chip[i];
  if (opt_.batch < 0) opt_.batch = 0;
  if (opt_.batch > kMaxBatchSamples) opt_.batch = kMaxBatchSamples;
}

void WireFeed::close_batch() {
  if (pending_n_ == 0) return;
  ready_ = WireItem{};
  const hal::ClassicalSample& last = pending_[pending_n_ - 1];
  const std::uint32_t age = opt_.batch_age_us > 0xFFFFu ? 0xFFFFu : opt_.batch_age_us;
  ready_.t = last.t + static_cast<hal::TimeNs>(age) * 1000;
  enc_.classical_batch(pending_, pending_n_, age, ready_.frame);  // 1 <= n <= kMaxBatchSamples: cannot fail
  ready_.source.kind = hal::InputEvent::Kind::Classical;
  ready_.source.classical = last;
  have_ready_ = true;
  pending_n_ = 0;
}

bool WireFeed::next(WireItem& out) {
  if (opt_.batch == 0) {
    hal::InputEvent ev;
    if (!src_.next(ev)) return false;
    out = to_wire(ev, enc_, chip_, line_);
    return true;
  }
  for (;;) {
    if (!have_peek_ && !src_done_) {
      have_peek_ = src_.next(peek_);
      src_done_ = !have_peek_;
    }
    // A classical sample that closes a batch (full, or after a counter break)
    // needs ready_ free: the waiting frame goes first.
    const bool closes = have_peek_ && peek_.kind == hal::InputEvent::Kind::Classical &&
                        (pending_n_ + 1 >= opt_.batch ||
                         (pending_n_ > 0 && peek_.classical.seq != pending_[pending_n_ - 1].seq + 1u));
    if (have_ready_ && (!have_peek_ || hal::event_time(peek_) >= ready_.t || closes)) {
      out = ready_;
      have_ready_ = false;
      return true;
    }
    if (!have_peek_) {
      if (pending_n_ == 0) return false;
      close_batch();
      continue;
    }
    have_peek_ = false;
    if (peek_.kind != hal::InputEvent::Kind::Classical) {
      out = to_wire(peek_, enc_, chip_, line_);
      return true;
    }
    if (pending_n_ > 0 && peek_.classical.seq != pending_[pending_n_ - 1].seq + 1u) {
      // A counter break: the pending samples go in a shorter frame (ready_
      // is free: released above).
      close_batch();
    }
    pending_[pending_n_++] = peek_.classical;
    if (pending_n_ == opt_.batch) close_batch();
  }
}

}  // namespace qfusion::protocol
