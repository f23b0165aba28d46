// The small interfaces a backend implements (after ArduPilot's AP_HAL split):
// the engine and the tools see only these, never a device.
//   Clock        linux_backend::MonotonicClock, sim::VirtualClock; the shared
//                pipeline (platform/pipeline) stamps its outputs with it.
//   EventSource  sim::Scenario, sim::FaultInjector; the simulated backend,
//                protocol::WireFeed and the scenario recorder read one.
//   OutputSink   pipeline::Pipeline (qfusiond, both backends), the replay
//                tool, the simulator's runs and the tests.
// The Linux backend's inputs are file descriptors drained in batches
// (CanSocket, GpioTrigger): raw frames and edges, not HAL events, since the
// assembler that turns them into events is shared with the replay tool.
#pragma once

#include "qfusion/hal/events.hpp"

namespace qfusion::hal {

// Monotonic time source. The Linux backend reads CLOCK_MONOTONIC; the
// simulated backend advances a virtual clock.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeNs now() const = 0;
};

// One input event of any kind, in the order the backend delivers them.
struct InputEvent {
  enum class Kind : std::uint8_t { Classical, Trigger, Readout };
  Kind kind = Kind::Classical;
  ClassicalSample classical{};
  ShotTrigger trigger{};
  ShotReadout readout{};
};

// The time an event is ordered by: the sample's and the trigger's own
// stamps, the readout's arrival.
constexpr TimeNs event_time(const InputEvent& ev) {
  switch (ev.kind) {
    case InputEvent::Kind::Classical: return ev.classical.t;
    case InputEvent::Kind::Trigger: return ev.trigger.t;
    case InputEvent::Kind::Readout: return ev.readout.t_rx;
  }
  return 0;
}

// Anything that yields input events in timestamp order: a scenario, with or
// without injected faults.
class EventSource {
 public:
  virtual ~EventSource() = default;
  // Writes the next event and returns true, or returns false at the end.
  virtual bool next(InputEvent& out) = 0;
};

// Where the engine's outputs go (CAN frames, a CSV file, a test recorder).
class OutputSink {
 public:
  virtual ~OutputSink() = default;
  virtual void on_fused(const FusedOutput& out) = 0;
  virtual void on_shot(const ShotStatus& status) = 0;
};

}  // namespace qfusion::hal
