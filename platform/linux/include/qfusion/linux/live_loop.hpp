// The real-time loop of qfusiond on Linux: one thread, one epoll set over
//   the CAN socket (input frames and bus error frames),
//   the GPIO line's event fd (trigger edges),
//   a timerfd watchdog (1 s: clock re-estimate, input watchdog, duration),
//   a signalfd (SIGINT / SIGTERM: clean shutdown).
// Each wakeup drains every ready fd to EAGAIN into fixed arrays, maps CAN
// stamps onto CLOCK_MONOTONIC and pushes everything into the shared
// pipeline::Pipeline (assembler -> engine -> output stage, the data path of
// the simulated backend too), which pops in time order, records each
// processed item (off-thread, Recorder), feeds the engine and hands the
// outputs back as CAN frames (Port::transmit), one write() each, stamped by
// a MonotonicClock. Trigger numbering, glitch and missing-trigger rules live
// in the assembler (protocol::TriggerConfig), so live and replay agree.
// Nothing in the loop allocates: every buffer is sized in setup().
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "qfusion/core/engine.hpp"
#include "qfusion/linux/batch_stamps.hpp"
#include "qfusion/linux/bus_state.hpp"
#include "qfusion/linux/can_socket.hpp"
#include "qfusion/linux/checkpointer.hpp"
#include "qfusion/linux/clock_map.hpp"
#include "qfusion/linux/gpio_trigger.hpp"
#include "qfusion/linux/latency_histogram.hpp"
#include "qfusion/linux/recorder.hpp"
#include "qfusion/linux/rt_setup.hpp"
#include "qfusion/pipeline/nav_stats.hpp"
#include "qfusion/pipeline/pipeline.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/event_assembler.hpp"

namespace qfusion::linux_backend {

struct LiveConfig {
  CanSocketConfig can;              // rx_ids are filled from ids (unless kernel_filter is off)
  bool kernel_filter = true;        // CAN_RAW_FILTER on the input ids; off: receive all, decoder counts UnknownId
  protocol::FrameIds ids;
  int readout_channels = 1;         // 1 or 2 readout ids
  bool use_hw_stamps = true;        // prefer the hardware stamp when the driver gives one
  bool gpio_enabled = true;
  GpioConfig gpio;
  protocol::TriggerConfig trigger{1'000'000'000, 200'000'000, 1.5, 0};
  RtConfig rt;
  ClockMapConfig clock;
  std::int64_t hold_ns = 0;         // assembler release watermark: now - hold
  std::int64_t tick_ns = 1'000'000'000;   // watchdog timer period
  std::int64_t input_timeout_ns = 2'000'000'000;  // no input frame this long: kWatchdog
  double duration_s = 0.0;          // stop after this long (0: until a signal)
  std::string record_dir;           // empty: no recording
  bool record_outputs = true;       // also DIR/out.log (transmitted frames)
  bool print_shots = false;         // one text line per shot status
  std::uint32_t decimation = 1;     // [output] decimation (pipeline::FusedDecimator)
  std::uint32_t nav_every = 0;      // [output] navigation_rate_hz as samples per set (pipeline::NavOutput)
};

struct LatencyStats {
  std::uint64_t count = 0;
  double min_us = 0, median_us = 0, p99_us = 0, max_us = 0, mean_us = 0;
};

class LiveLoop final : public pipeline::Port {
 public:
  LiveLoop(const LiveConfig& cfg, const core::EngineConfig& engine_cfg);
  ~LiveLoop() override;

  // Opens every fd, applies the RT set-up (warnings only), starts the
  // recorder. Call from the thread that will run(); SIGINT/SIGTERM must be
  // blocked in every thread before (block_shutdown_signals()).
  bool setup(std::string& error);
  // Runs until a signal or the configured duration. Returns 0 on a clean stop.
  int run();

  // Periodic checkpoints from the loop (poll each wakeup, a last one at a
  // clean stop); attach after setup(), resume through engine() before run().
  void attach_checkpointer(Checkpointer* c) { ckpt_ = c; }
  core::Engine& engine() { return pipe_->engine(); }

  // Stats as "key value" lines (also printed at exit).
  std::string stats_text() const;
  const RtReport& rt_report() const { return rt_; }
  LatencyStats classical_latency() const;

  // pipeline::Port
  void transmit(const protocol::CanFrame& f) override;
  std::uint16_t environment_health() override;
  void fused_sent(const hal::FusedOutput& out) override;
  void shot_sent(const hal::ShotStatus& st) override;

 private:
  static constexpr std::size_t kCanBatch = 256;
  static constexpr std::size_t kEdgeBatch = 64;

  void on_can_ready();
  void on_gpio_ready();
  void push_edges(std::size_t n);
  void on_tick();

  LiveConfig cfg_;
  core::EngineConfig engine_cfg_;
  CanSocket can_;
  GpioTrigger gpio_;
  ClockMapper clock_;
  BusMonitor bus_;
  Recorder rec_;
  RtReport rt_{};
  MonotonicClock mono_;
  BatchStampFilter batch_stamps_;  // CAN FD batch frames' stamps (can.fd)
  std::unique_ptr<pipeline::Pipeline> pipe_;

  Checkpointer* ckpt_ = nullptr;

  int ep_ = -1, timer_ = -1, sig_ = -1;
  bool stop_ = false;

  std::unique_ptr<CanRx[]> rx_;
  std::array<GpioEdge, kEdgeBatch> edges_{};

  // Time bookkeeping.
  std::int64_t t_start_ = 0;
  std::int64_t last_input_ = 0;
  std::int64_t cpu_start_ns_ = 0;
  bool watchdog_flag_ = false;
  bool gpio_lost_ = false;
  std::uint64_t wakeups_ = 0;
  std::uint64_t ticks_ = 0;
  std::uint64_t user_stamps_ = 0, kernel_stamps_ = 0, hw_stamps_ = 0;
  std::uint64_t assembler_full_ = 0;
  std::uint64_t max_batch_ = 0;
  long minflt_start_ = 0, majflt_start_ = 0;

  // Latency (kernel rx stamp of a classical frame -> after its fused frame's write).
  LatencyHistogram lat_;

  // "Since the last status" health baselines.
  std::uint64_t last_refused_ = 0, last_log_dropped_ = 0, last_gpio_full_ = 0;
  std::uint64_t last_socket_drops_ = 0;
};

// Blocks SIGINT and SIGTERM in the calling thread (call before starting any
// thread, so every thread inherits the mask and the signalfd gets them).
void block_shutdown_signals();

}  // namespace qfusion::linux_backend
