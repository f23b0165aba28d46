// qfusiond's configuration: a TOML file (toml++) read into DaemonConfig.
//
// Every key is validated: unknown keys are refused, wrong types and values
// out of range are reported with the dotted key and its allowed range, e.g.
//   engine.atom.half_interrogation_s = 20: must be > 0 and <= 10 s
// The engine part is checked by core::validate (its field names are the TOML
// keys under [engine]). All problems are collected, not just the first.
// platform/examples/qfusiond.toml documents every key.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/core/names.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/event_assembler.hpp"

namespace qfusion::config {

enum class Backend : std::uint8_t { Linux, Sim };

// The names of [backend] and qfusiond --backend ("auto" is no backend: the
// configuration resolves it to one of these).
inline constexpr core::EnumName<Backend> kBackendNames[] = {{Backend::Linux, "linux"}, {Backend::Sim, "sim"}};

const char* to_string(Backend b);

}  // namespace qfusion::config

template <>
struct qfusion::core::EnumNames<qfusion::config::Backend> {
  static constexpr std::span<const EnumName<config::Backend>> names{config::kBackendNames};
  static constexpr std::span<const EnumName<config::Backend>> aliases{};
};

namespace qfusion::config {

struct CanSettings {
  std::string interface = "vcan0";
  protocol::FrameIds ids{};       // extended ids carry protocol::kCanEffFlag
  bool extended_ids = false;      // can.ids.extended: all ids 29-bit
  bool kernel_filter = true;      // CAN_RAW_FILTER on the input ids
  bool hw_timestamps = true;      // prefer hardware receive stamps when the driver has them
  // can.fd: CAN FD input (CAN_RAW_FD_FRAMES, batch frames; the interface's
  // MTU must be 72). Not given: on when engine.classical.rate_hz > kFdAboveHz.
  bool fd = false;
  static constexpr double kFdAboveHz = 1000.0;
  // can.rx_burst_frames: the socket receive buffer holds this many frames
  // unread (docs/linux-backend.md, "Bursts"); 0: the kernel's default size.
  int rx_burst_frames = 4096;
  static constexpr int kMaxRxBurstFrames = 1 << 20;
};

// [output]: what qfusiond sends.
struct OutputSettings {
  // One fused frame per `decimation` classical samples, carrying the mean
  // of their fused accelerations (pipeline::FusedDecimator); 1: every sample.
  int decimation = 1;
  static constexpr int kMaxDecimation = 1000;
  // One navigation set (protocol/nav_codec.hpp) per classical_rate /
  // navigation_rate_hz samples (a whole number); 0: no navigation frames.
  double navigation_rate_hz = 0.0;
};

struct GpioSettings {
  bool enabled = true;
  std::string chip = "gpiochip0"; // chip name (gpiochipN), path or label
  int line_offset = 0;            // used when line_name is empty
  std::string line_name;          // line name, looked up on the chip
  double min_cycle_s = core::TimingConfig{}.min_trigger_period_s;  // closer edges are glitches (default: engine's)
  double cycle_s = 1.0;           // nominal cycle for missing-trigger detection; 0: off
  double missing_factor = 1.5;    // gap > factor * cycle: cycles missed
  int resync_after = 2;           // readouts of this many triggers in a row off by one offset: adopt it; 0: off
};

struct LoopSettings {
  double hold_s = 0.0;            // assembler hold (reorder window)
  double tick_s = 1.0;            // watchdog timer period
  double input_timeout_s = 2.0;   // no input for this long: watchdog health flag
  double duration_s = 0.0;        // stop after this long; 0: until SIGINT / SIGTERM
};

struct RealtimeSettings {
  int sched_fifo_priority = 0;    // 0: stay SCHED_OTHER, 1..99: SCHED_FIFO
  int cpu = -1;                   // -1: no affinity
  bool mlockall = true;
  // mlockall with MCL_ONFAULT: pages are locked as they are first touched
  // (the loop's are before it starts), not every page of every library.
  bool mlock_on_fault = true;
  int prefault_stack_kb = 256;
};

struct PathSettings {
  std::string state_dir;          // estimator checkpoints (empty: $STATE_DIRECTORY, else none)
  std::string log_dir;            // text log; empty: stderr
  double checkpoint_period_s = 10.0;     // checkpoint every this long (and at clean shutdown)
  double checkpoint_max_age_s = 86400.0; // an older checkpoint is refused at start
};

struct RecordingSettings {
  bool enabled = false;
  std::string dir = "recording";  // can.log, gpio.log (+ out.log)
  bool outputs = true;            // also record the transmitted frames (out.log)
};

// The simulated backend's run; the defaults are the simulator's
// (sim::ScenarioConfig, which this library does not link: a test keeps them
// equal), but for a shorter duration.
struct SimSettings {
  std::uint64_t seed = 1;
  std::uint64_t run_index = 0;
  double duration_s = 60.0;
  double pacing = 1.0;            // 1: real time, 2: twice as fast, 0: as fast as possible
  double shot_period_s = 1.0;
  double trigger_offset_s = 1.3e-3;
  double readout_latency_s = 20e-3;
  double truth_sigma_a = 1.0;     // m/s^2
  double truth_corner_hz = 0.1;   // Hz
  double const_bias = 1e-3;       // classical constant bias [m/s^2]
  double scale_factor = 0.0;      // classical scale-factor error
  // The truth profile (qfusion-sim; qfusiond's backend runs gm, or static).
  enum class Truth : std::uint8_t { GaussMarkov, Sled, Vibration, Static };
  Truth truth = Truth::GaussMarkov;
  // The true sensor's errors where they differ from the filter's model
  // ([engine]); < 0: the engine's value (the sensor is what the filter assumes).
  double white_sigma = -1.0;      // per sample [m/s^2]
  double gm_sigma = -1.0;         // [m/s^2]
  double gm_tau_s = -1.0;         // [s]
};

// A sensor parameter given in datasheet units: the key and value as written,
// the model parameter it set (echoed by qfusion-sim run --print-config).
struct DatasheetValue {
  std::string model_key;  // e.g. "engine.classical.white_sigma"
  std::string key;        // e.g. "engine.classical.noise_density_ug_per_rthz"
  double value = 0.0;     // as written
  std::string unit;       // e.g. "ug/sqrt(Hz)"
};

struct DaemonConfig {
  core::EngineConfig engine{};
  Backend backend = Backend::Sim;
  CanSettings can{};
  OutputSettings output{};
  GpioSettings gpio{};
  LoopSettings loop{};
  RealtimeSettings realtime{};
  PathSettings paths{};
  RecordingSettings recording{};
  SimSettings sim{};
  std::vector<DatasheetValue> datasheet;  // in the order read

  // The assembler's trigger rule from [gpio].
  protocol::TriggerConfig trigger() const;
};

struct ConfigResult {
  bool ok = true;
  std::vector<std::string> errors;  // each "key[ = value]: problem (allowed ...)"
  std::string message() const;      // the errors, one per line
};

// Parses TOML text. `source` names the file in messages.
ConfigResult parse_config(std::string_view toml_text, DaemonConfig& out, std::string_view source = "config");
ConfigResult load_config_file(const std::string& path, DaemonConfig& out);

// Maps a core::validate field ("atom.half_interrogation_s") to its key.
std::string engine_key(const char* core_field);

}  // namespace qfusion::config
