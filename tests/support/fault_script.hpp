// A deterministic event stream that drives every fault reaction of the
// engine, one reaction per time segment, so a test can check each reaction's
// counter segment by segment (and that none of them allocates).
//
// The base is a clean generate() stream; the script then edits it by time:
// classical spikes, bias steps above and below classical.max_jump, stuck
// readings, NaN/inf and out-of-range readings, a bus-off outage longer than
// the aiding timeout, loss of contrast, and late, missing, duplicate and
// beyond-the-fringe readouts. Fault times and sizes are fixed (no random
// draws beyond the base stream's). The spike, step and stuck tests must be on
// (classical.max_jump = kScriptMaxJump, classical.stuck_samples =
// kScriptStuckSamples).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "event_gen.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::testsupport {

enum class Segment : int {
  WarmUp,     // clean: the bias converges
  Spike,      // single readings 1 m/s^2 off
  Step,       // a 0.3 m/s^2 bias step up, then down (above max_jump)
  Stuck,      // three runs of 40 bit-identical readings
  NonFinite,  // NaN, +inf, -inf readings
  Range,      // +-5000 m/s^2 readings
  SmallStep,  // a 0.02 m/s^2 bias step up, then down: refused, then re-acquired
  BusOff,     // 12 s without any CAN input (classical and readouts); triggers go on
  Contrast,   // 30 s of fringe contrast x 0.6
  Late,       // every third shot's readouts 0.7 s after the trigger
  Missing,    // every third shot without readouts
  Duplicate,  // every third shot's readouts sent twice, 1 ms apart
  Beyond,     // every third shot's signals beyond the fringe (+-1.2) or NaN
  Tail,       // clean again
  kCount
};
inline constexpr int kSegments = static_cast<int>(Segment::kCount);
const char* to_string(Segment s);

struct ScriptedCounts {
  std::uint64_t spikes = 0;              // spiked readings
  std::uint64_t steps = 2;               // large steps (up, down)
  std::uint64_t stuck_flagged = 0;       // readings the stuck test must flag
  std::uint64_t nonfinite = 0;
  std::uint64_t range = 0;
  std::uint64_t bus_off_triggers = 0;    // shots inside the outage
  std::uint64_t contrast_shots = 0;
  std::uint64_t late_shots = 0, late_readouts = 0;
  std::uint64_t missing_shots = 0;
  std::uint64_t duplicate_readouts = 0;
  std::uint64_t beyond_shots = 0;
};

struct ScriptedStream {
  std::vector<hal::InputEvent> events;      // delivery order
  std::size_t segment_begin[kSegments + 1];  // first event of each segment; [kSegments] = end
  double segment_t0_s[kSegments + 1];        // segment start, s after t_start
  ScriptedCounts injected;
};

// Stuck and spike thresholds the script's faults are sized for.
inline constexpr double kScriptMaxJump = 0.15;   // m/s^2, as the fault campaign
inline constexpr int kScriptStuckSamples = 20;

// `base` sets the truth, the sensors and the channel count; its duration and
// fault rates are overridden.
ScriptedStream scripted_fault_stream(GenConfig base);

}  // namespace qfusion::testsupport
