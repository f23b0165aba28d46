// Offline replay of a recording through core::Engine, producing the frames
// the live daemon transmitted: the same EventAssembler processing in the
// recorded order, the same engine, the same OutputStage (with the recorded
// health records), then Engine::flush() at the end as at a clean shutdown.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>

#include "qfusion/core/config.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/hal/interfaces.hpp"
#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/output_stage.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/recording_stream.hpp"

namespace qfusion::protocol {

class Replayer final : public hal::OutputSink {
 public:
  // Called for every output frame with the time of the input item whose
  // processing emitted it (the end of the recording for flush outputs).
  using FrameFn = std::function<void(hal::TimeNs t, const CanFrame& f)>;

  Replayer(const core::EngineConfig& engine, const FrameIds& ids, const TriggerConfig& trigger);

  void set_frame_sink(FrameFn fn) { frame_fn_ = std::move(fn); }
  void set_output_sink(hal::OutputSink* sink) { user_ = sink; }   // also gets fused / status records
  void set_item_sink(std::function<void(const AssembledItem&)> fn) { item_fn_ = std::move(fn); }

  // Feeds the whole recording, then flushes the engine.
  void run(const Recording& rec);
  // The same from the files (the same items in the same order, memory
  // independent of the length); false when a read error cut a file short.
  bool run(RecordingStream& rec);

  // Pieces of run(), for callers that drive the order themselves.
  void feed(const AssembledItem& item);
  void finish();

  const core::Engine& engine() const { return *engine_; }
  core::Engine& engine() { return *engine_; }  // e.g. set_filter_observer
  const EventAssembler& assembler() const { return asm_; }
  EventAssembler& assembler() { return asm_; }
  const OutputStage& output() const { return out_; }
  std::uint64_t fused_frames() const { return fused_; }
  std::uint64_t status_sets() const { return sets_; }
  std::uint64_t health_records_used() const { return health_used_; }
  std::uint64_t health_records_missing() const { return health_missing_; }

  void on_fused(const hal::FusedOutput& o) override;
  void on_shot(const hal::ShotStatus& st) override;

 private:
  EventAssembler asm_;
  OutputStage out_;
  std::unique_ptr<core::Engine> engine_;
  // The n-th call gives the n-th status set its recorded health flags;
  // false (or unset) when there is none.
  std::function<bool(std::uint16_t&)> health_;
  FrameFn frame_fn_;
  std::function<void(const AssembledItem&)> item_fn_;
  hal::OutputSink* user_ = nullptr;
  hal::TimeNs now_ = 0;
  std::uint64_t fused_ = 0, sets_ = 0, health_used_ = 0, health_missing_ = 0;
};

}  // namespace qfusion::protocol
