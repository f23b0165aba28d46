// qfusiond's data path in a test: pipeline::Pipeline (hold 0: push each wire
// item, release all) with what a backend lends it -- the recording files,
// the transmitted frames, the environment health -- so a "live equals
// replay" test checks the code the daemon runs.
#pragma once

#include <cstdint>
#include <vector>

#include "qfusion/hal/interfaces.hpp"
#include "qfusion/pipeline/pipeline.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/wire_feed.hpp"
#include "recording_sink.hpp"

namespace qfusion::testsupport {

struct TimedFrame {
  hal::TimeNs t;
  protocol::CanFrame f;
};

// The clock the live run stamps its outputs with: the receive time of the
// input item last processed, the time the replay gives each output frame
// (the daemon's own clock is CLOCK_MONOTONIC, which a replay cannot know).
class ItemClock final : public hal::Clock {
 public:
  hal::TimeNs now() const override { return t_; }
  void set(hal::TimeNs t) { t_ = t; }

 private:
  hal::TimeNs t_ = 0;
};

class LiveRun final : public pipeline::Port, public pipeline::Record {
 public:
  // The environment health flags of the n-th status set (the Linux loop's
  // bus and real-time flags).
  using EnvFn = std::uint16_t (*)(std::uint64_t set);
  static std::uint16_t healthy(std::uint64_t) { return 0; }

  // w: the recording (may be null); not owned.
  LiveRun(const pipeline::PipelineConfig& cfg, protocol::RecordingWriter* w, EnvFn env = healthy)
      : w_(w), env_(env), pipe_(cfg, clock_, *this, this) {}

  void receive_item(const protocol::WireItem& wi) {
    const bool pushed =
        wi.is_edge ? pipe_.push_edge(wi.edge) : pipe_.push_frame(wi.frame, wi.t, hal::TimeSource::Kernel);
    refused += pushed ? 0 : 1;
    pipe_.release(INT64_MAX);
  }
  void finish() { pipe_.finish(); }
  void stop_recording() { w_ = nullptr; }
  const pipeline::Pipeline& pipe() const { return pipe_; }

  // pipeline::Port
  void transmit(const protocol::CanFrame&) override { ++transmitted; }
  std::uint16_t environment_health() override { return env_(sets_++); }
  void fused_sent(const hal::FusedOutput& o) override { sink.on_fused(o); }
  void shot_sent(const hal::ShotStatus& st) override { sink.on_shot(st); }

  // pipeline::Record
  void item(const protocol::AssembledItem& it) override {
    clock_.set(it.t);
    if (w_ != nullptr) w_->item(it);
  }
  void output(hal::TimeNs t, const protocol::CanFrame& f) override { frames.push_back({t, f}); }
  void health(hal::TimeNs t, std::uint16_t flags, std::uint64_t frames_before) override {
    if (w_ != nullptr) w_->health(t, flags, frames_before);
  }

  std::vector<TimedFrame> frames;  // as recorded (out.log)
  std::uint64_t transmitted = 0;   // frames put on the wire
  std::uint64_t refused = 0;       // pushes the assembler refused (full)
  RecordingSink sink;              // the outputs, after they were sent

 private:
  protocol::RecordingWriter* w_;
  EnvFn env_;
  ItemClock clock_;
  std::uint64_t sets_ = 0;
  pipeline::Pipeline pipe_;
};

}  // namespace qfusion::testsupport
