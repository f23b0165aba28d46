// HAL input events -> what the wire carries: classical samples and readouts
// as CAN frames (Encoder), triggers as rising GPIO edges. Used by the
// simulator feeder (qfusion-sim-feed plays these onto vcan / gpio-sim), by
// the scenario recorder and by the tests. Allocation-free.
#pragma once

#include <cstdint>

#include "qfusion/hal/interfaces.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/gpio_log.hpp"

namespace qfusion::protocol {

struct WireItem {
  bool is_edge = false;
  hal::TimeNs t = 0;            // when it is on the wire (frame receive / edge time)
  CanFrame frame{};             // !is_edge
  GpioEdge edge{};              // is_edge
  hal::InputEvent source{};     // the event it came from
};

// Encodes one event (the Encoder keeps no state for input frames).
WireItem to_wire(const hal::InputEvent& ev, Encoder& enc, const char* chip, std::uint32_t line);

// Pulls events from a source and hands them out as wire items.
class WireFeed {
 public:
  WireFeed(hal::EventSource& src, const FrameIds& ids, const char* chip = "gpiochip0", std::uint32_t line = 0);
  bool next(WireItem& out);

 private:
  hal::EventSource& src_;
  Encoder enc_;
  char chip_[32] = {};
  std::uint32_t line_ = 0;
};

// What the daemon would do with a wire item it received: push it, release
// everything (hold 0) and call fn(const AssembledItem&) per processed item.
template <class Fn>
void receive(EventAssembler& a, const WireItem& w, Fn&& fn) {
  if (w.is_edge) {
    a.push_edge(w.edge);
  } else {
    a.push_frame(w.frame, w.t, hal::TimeSource::Kernel);
  }
  AssembledItem it;
  while (a.pop_all(it)) fn(it);
}

}  // namespace qfusion::protocol
