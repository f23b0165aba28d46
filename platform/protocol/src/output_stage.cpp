#include "qfusion/protocol/output_stage.hpp"

namespace qfusion::protocol {

core::EngineCounters OutputStage::status_counters(const core::EngineCounters& engine, const EventAssembler& a) {
  core::EngineCounters c = engine;
  c.trigger_glitches += a.trigger_counters().glitches;
  c.triggers_dropped_time += a.trigger_counters().backwards;
  c.readouts_no_trigger += a.trigger_counters().readouts_withheld;  // the engine never saw them
  return c;
}

int OutputStage::status(const hal::ShotStatus& st, const core::EngineCounters& engine, const EventAssembler& a,
                        std::uint16_t env_flags, CanFrame out[Encoder::kStatusFrames]) {
  const std::uint64_t rejects = a.decode_counters().rejected_total();
  std::uint16_t h = static_cast<std::uint16_t>(env_flags & ~kDerivedFlags);
  if (rejects != last_rejects_) h = static_cast<std::uint16_t>(h | health_flags::kDecodeRejects);
  last_rejects_ = rejects;
  last_health_ = h;
  ++sets_;
  return enc_.status(st, status_counters(engine, a), h, out);
}

}  // namespace qfusion::protocol
