// The one data path of qfusiond, shared by the Linux and the simulated
// backend: wire frames and GPIO edges -> protocol::EventAssembler (order,
// decode, trigger rules) -> core::Engine -> protocol::OutputStage (CAN
// frames, the fused output decimated by FusedDecimator) -> the wire and the recording, with the counters of what was sent.
// The backends differ only in where the frames and edges come from and how
// time passes (the hal::Clock the outputs are stamped with).
// Allocation-free after construction (the engine and the assembler are).
#pragma once

#include <cstdint>

#include "qfusion/core/engine.hpp"
#include "qfusion/hal/interfaces.hpp"
#include "qfusion/pipeline/fused_decimator.hpp"
#include "qfusion/pipeline/nav_output.hpp"
#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/output_stage.hpp"

namespace qfusion::pipeline {

// Where the pipeline writes what it processed and sent: the Linux backend's
// off-thread Recorder, or protocol::RecordingWriter (same three calls).
class Record {
 public:
  virtual ~Record() = default;
  virtual void item(const protocol::AssembledItem& it) = 0;               // can.log / gpio.log
  virtual void output(hal::TimeNs t, const protocol::CanFrame& f) = 0;      // out.log
  virtual void health(hal::TimeNs t, std::uint16_t flags, std::uint64_t frames_before) = 0;  // gpio.log
};

// What a backend lends the pipeline besides its clock.
class Port {
 public:
  virtual ~Port() = default;
  // Puts one output frame on the wire (the simulated backend has none).
  virtual void transmit(const protocol::CanFrame& f) = 0;
  // The health flags only the backend knows (bus, clock mapping, log queue);
  // asked once per status set, before it is encoded.
  virtual std::uint16_t environment_health() = 0;
  // After an output went out: printing, latency.
  virtual void fused_sent(const hal::FusedOutput&) {}
  virtual void shot_sent(const hal::ShotStatus&) {}
};

struct PipelineConfig {
  protocol::FrameIds ids;
  protocol::TriggerConfig trigger{};
  core::EngineConfig engine{};
  std::uint32_t decimation = 1;  // one fused frame per this many engine outputs (FusedDecimator)
  std::uint32_t nav_every = 0;   // one navigation set per this many engine outputs (NavOutput); 0: none
};

class Pipeline final : public hal::OutputSink {
 public:
  // record may be null (no recording). clock stamps the recorded outputs.
  Pipeline(const PipelineConfig& cfg, const hal::Clock& clock, Port& port, Record* record);
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Buffered input (the Linux backend): false when the assembler is full
  // (release some, push again).
  bool push_frame(const protocol::CanFrame& f, hal::TimeNs t, hal::TimeSource src, bool crc_checked = false) {
    return asm_.push_frame(f, t, src, crc_checked);
  }
  bool push_edge(const protocol::GpioEdge& e) { return asm_.push_edge(e); }
  // Processes every buffered item up to the watermark, in time order.
  void release(hal::TimeNs watermark);
  std::size_t buffered() const { return asm_.buffered(); }

  // Unbuffered input (a source already in time order: the simulated backend).
  void process_frame(const protocol::CanFrame& f, hal::TimeNs t, hal::TimeSource src) {
    asm_.process_frame(f, t, src, item_);
    handle(item_);
  }
  void process_edge(const protocol::GpioEdge& e) { handle(asm_.process_edge(e)); }

  // End of a run: everything buffered, then the engine's pending shots.
  void finish();

  core::Engine& engine() { return engine_; }
  const core::Engine& engine() const { return engine_; }
  const protocol::EventAssembler& assembler() const { return asm_; }
  // The receive time of the input item being processed (-1 outside one):
  // an output sent now was caused by it.
  hal::TimeNs processing_t() const { return processing_t_; }
  std::uint64_t fused_sent() const { return fused_sent_; }
  std::uint32_t decimation() const { return dec_.factor(); }
  std::uint64_t status_sets_sent() const { return status_sets_sent_; }
  const NavOutput& nav_output() const { return nav_; }

  // hal::OutputSink (the engine's outputs)
  void on_fused(const hal::FusedOutput& out) override;
  void on_shot(const hal::ShotStatus& st) override;

 private:
  void handle(const protocol::AssembledItem& item);
  void send(const protocol::CanFrame& f);
  [[gnu::noinline]] void send_fused();
  [[gnu::noinline]] void send_nav(const hal::FusedOutput& out);

  const hal::Clock& clock_;
  Port& port_;
  Record* record_;
  protocol::EventAssembler asm_;
  protocol::AssembledItem item_{};  // reused per item (not zeroed per frame)
  protocol::OutputStage out_;
  FusedDecimator dec_;
  hal::FusedOutput decimated_{};  // the block's output (not zeroed per sample)
  NavOutput nav_;
  core::Engine engine_;
  hal::TimeNs processing_t_ = -1;
  std::uint64_t fused_sent_ = 0;
  std::uint64_t status_sets_sent_ = 0;
};

}  // namespace qfusion::pipeline
