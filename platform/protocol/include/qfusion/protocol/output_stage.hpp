// The daemon's output side, shared by qfusiond and qfusion-replay so both
// produce the same frames: engine outputs -> CAN frames.
//
// Health flags of a status set = the caller's environment flags (bus state,
// socket drops, clock, real-time, log, watchdog, unconfigured engine: what a
// recording cannot derive; the daemon records them as health records in the
// edge log) with kDecodeRejects replaced by what the assembler says (set when
// the decoder rejected a frame since the previous set). The fault counters
// are the engine's plus the edges the assembler refused before the engine
// (glitches -> trigger_glitches, backwards -> triggers_dropped_time).
#pragma once

#include <cstdint>

#include "qfusion/core/counters.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/event_assembler.hpp"

namespace qfusion::protocol {

class OutputStage {
 public:
  static constexpr std::uint16_t kDerivedFlags = health_flags::kDecodeRejects;

  explicit OutputStage(const FrameIds& ids) : enc_(ids) {}

  CanFrame fused(const hal::FusedOutput& o) { return enc_.fused(o); }

  // One status set (Encoder::kStatusFrames frames); returns the count.
  int status(const hal::ShotStatus& st, const core::EngineCounters& engine, const EventAssembler& a,
             std::uint16_t env_flags, CanFrame out[Encoder::kStatusFrames]);

  // What status() adds to the engine's counters.
  static core::EngineCounters status_counters(const core::EngineCounters& engine, const EventAssembler& a);

  std::uint64_t status_sets() const { return sets_; }
  std::uint16_t last_health() const { return last_health_; }

 private:
  Encoder enc_;
  std::uint64_t last_rejects_ = 0;
  std::uint64_t sets_ = 0;
  std::uint16_t last_health_ = 0;
};

}  // namespace qfusion::protocol
