// The engine tests' harness: an engine wired to a recording sink, lookups
// into a generated event stream, and the counter sums of counters.hpp.
#pragma once

#include <catch2/catch.hpp>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "qfusion/core/engine.hpp"
#include "qfusion/hal/events.hpp"
#include "recording_sink.hpp"

namespace qfusion::testsupport {

struct Run {
  RecordingSink sink;
  core::Engine eng;
  explicit Run(const core::EngineConfig& c) : eng(c, sink) {}
  void feed(const std::vector<hal::InputEvent>& evs) {
    for (const hal::InputEvent& e : evs) eng.on_event(e);
  }
  const hal::ShotStatus* shot(std::uint32_t seq) const {
    for (const hal::ShotStatus& s : sink.shots)
      if (s.seq == seq) return &s;
    return nullptr;
  }
  std::size_t shots_with_seq(std::uint32_t seq) const {
    std::size_t n = 0;
    for (const hal::ShotStatus& s : sink.shots) n += (s.seq == seq) ? 1 : 0;
    return n;
  }
};

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::size_t find_readout(const std::vector<hal::InputEvent>& ev, std::uint32_t seq, int ch = 0) {
  for (std::size_t i = 0; i < ev.size(); ++i)
    if (ev[i].kind == hal::InputEvent::Kind::Readout && ev[i].readout.seq == seq && ev[i].readout.channel == ch)
      return i;
  return ev.size();
}

inline std::size_t find_classical(const std::vector<hal::InputEvent>& ev, hal::TimeNs t) {
  for (std::size_t i = 0; i < ev.size(); ++i)
    if (ev[i].kind == hal::InputEvent::Kind::Classical && ev[i].classical.t == t) return i;
  return ev.size();
}

// Counter groups must add up exactly as counters.hpp says.
inline void check_sums(const core::EngineCounters& c) {
  CHECK(c.classical_received ==
        c.classical_accepted + c.classical_held_nonfinite + c.classical_held_range + c.classical_dropped_time);
  CHECK(c.triggers_received == c.triggers_accepted + c.trigger_glitches + c.triggers_dropped_time + c.triggers_overflow);
  CHECK(c.readouts_received == c.readouts_matched + c.readouts_no_trigger + c.readouts_duplicate +
                                   c.readouts_bad_channel + c.readouts_late);
}

}  // namespace qfusion::testsupport
