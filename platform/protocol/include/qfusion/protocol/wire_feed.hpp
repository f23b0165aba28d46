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

// How classical samples go on the wire.
struct WireOptions {
  int batch = 0;                    // 0: one classical frame each; 1..kMaxBatchSamples: FD batch frames of that many
  std::uint32_t batch_age_us = 0;   // LastSampleAge: a batch frame is on the wire this long after its last sample
};

// Pulls events from a source and hands them out as wire items. With batching,
// consecutive samples (seq + 1, at most `batch`) share one FD frame sent at
// the last one's time + batch_age_us; a counter break or the end of the
// source sends a shorter batch. Other items keep their times, and a batch
// frame goes out after every item stamped before it (the wire is in time
// order as long as batch_age_us is below batch sample periods).
class WireFeed {
 public:
  WireFeed(hal::EventSource& src, const FrameIds& ids, const char* chip = "gpiochip0", std::uint32_t line = 0,
           const WireOptions& opt = {});
  bool next(WireItem& out);

 private:
  void close_batch();  // pending samples -> ready_

  hal::EventSource& src_;
  Encoder enc_;
  char chip_[32] = {};
  std::uint32_t line_ = 0;
  WireOptions opt_;
  hal::ClassicalSample pending_[kMaxBatchSamples]{};
  int pending_n_ = 0;
  bool have_ready_ = false;  // a closed batch frame waiting for its time
  WireItem ready_{};
  bool have_peek_ = false;   // the next source event, read ahead
  bool src_done_ = false;
  hal::InputEvent peek_{};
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
