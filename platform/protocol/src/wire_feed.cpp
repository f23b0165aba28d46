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

WireFeed::WireFeed(hal::EventSource& src, const FrameIds& ids, const char* chip, std::uint32_t line)
    : src_(src), enc_(ids), line_(line) {
  GpioEdge tmp{};
  set_chip(tmp, chip);
  for (std::size_t i = 0; i < sizeof chip_; ++i) chip_[i] = tmp.chip[i];
}

bool WireFeed::next(WireItem& out) {
  hal::InputEvent ev;
  if (!src_.next(ev)) return false;
  out = to_wire(ev, enc_, chip_, line_);
  return true;
}

}  // namespace qfusion::protocol
