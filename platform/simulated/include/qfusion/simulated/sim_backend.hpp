// The simulated backend of qfusiond: the [sim] scenario, turned into the CAN
// frames and trigger edges a board would deliver (protocol::to_wire), through
// the same pipeline as the Linux backend (pipeline::Pipeline), on a virtual
// clock that jumps to each event (hal::event_time). Paced in real time
// (sim.pacing = 1), faster, or as fast as possible (0); outputs printed and,
// with recording enabled, recorded like a live session (no CAN interface:
// nothing is transmitted).
#pragma once

#include <cstdint>
#include <string>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/pipeline/pipeline.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/sim/clock.hpp"

namespace qfusion::simulated {

enum class Print { None, Shots, All };

// What the daemon lends a run: the checkpoints and the stop request.
class RunControl {
 public:
  virtual ~RunControl() = default;
  virtual void start(core::Engine& engine) = 0;          // before the first event (resume)
  virtual void poll(const core::Engine& engine) = 0;     // a periodic checkpoint may be due
  virtual bool stop_requested() = 0;                     // a signal arrived
  virtual void finish(const core::Engine& engine) = 0;   // after the last output
};

// run()'s results, the daemon's exit codes.
constexpr int kRunOk = 0;
constexpr int kRunFailed = 1;      // e.g. the recording cannot be opened
constexpr int kRunBadConfig = 2;   // the scenario or the engine refuses the configuration

class SimBackend final : public pipeline::Port, public pipeline::Record {
 public:
  // program: the prefix of the messages on stderr (the caller's name, e.g.
  // "qfusiond"); the summary and printed outputs on stdout have none.
  SimBackend(const config::DaemonConfig& cfg, Print print, std::string program);

  int run(RunControl& control);
  // "key value" lines of the run (after run() returned kRunOk).
  const std::string& stats_text() const { return stats_; }

  // pipeline::Port: no wire, no environment.
  void transmit(const protocol::CanFrame&) override {}
  std::uint16_t environment_health() override { return 0; }
  void fused_sent(const hal::FusedOutput& o) override;
  void shot_sent(const hal::ShotStatus& st) override;

  // pipeline::Record: straight into the recording's files.
  void item(const protocol::AssembledItem& it) override;
  void output(hal::TimeNs t, const protocol::CanFrame& f) override;
  void health(hal::TimeNs t, std::uint16_t flags, std::uint64_t frames_before) override;

 private:
  bool open_recording();
  void feed(const hal::InputEvent& ev);

  const config::DaemonConfig& cfg_;
  Print print_;
  std::string prog_;
  sim::VirtualClock clock_;
  pipeline::Pipeline pipe_;
  protocol::Encoder enc_;
  protocol::RecordingWriter writer_;
  bool recording_ = false;
  std::string stats_;
};

}  // namespace qfusion::simulated
