// qfusion-sim-record: writes a simulated scenario as a session recording, as
// qfusiond would record it receiving the same input over CAN and GPIO
// (protocol::record_events), so qfusion-replay can be tested on the host.
//
//   qfusion-sim-record --config qfusiond.toml --out DIR [--seed N] [--duration S] [--expect]
//                      [--fd [--batch N] [--batch-age-us A]]
//
// --fd sends the classical samples as CAN FD batch frames (can.ids.classical_batch,
// N samples each, sent A us after the last one) instead of one classic frame each.
//
// DIR/can.log, DIR/gpio.log; with --expect also DIR/out.log, the frames a live
// qfusiond would transmit (from protocol::Replayer), for `qfusion-replay --expect`.
#include <CLI/CLI.hpp>

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "load_config.hpp"
#include "qfusion/config/daemon_config.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/replay.hpp"
#include "qfusion/sim/scenario.hpp"

int main(int argc, char** argv) {
  using namespace qfusion;
  CLI::App app{"qfusion-sim-record: write a simulated scenario as a qfusiond session recording"};
  std::string config_path, dir, chip = "gpiochip0";
  std::int64_t seed = -1;
  double duration = 0.0;
  double t_start = 1.0;
  unsigned line = 0;
  bool expect = false;
  bool fd = false;
  int batch = 8;
  unsigned batch_age_us = 20;
  app.add_option("--config", config_path, "qfusiond configuration (TOML): [engine], [sim], [can.ids], [gpio]")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", dir, "Output directory (created): can.log, gpio.log [, out.log]")->required();
  app.add_option("--seed", seed, "Override sim.seed");
  CLI::Option* duration_opt = app.add_option("--duration", duration, "Override sim.duration_s [s]");
  app.add_option("--t-start", t_start, "Monotonic time of the first sample [s]")->capture_default_str();
  app.add_option("--chip", chip, "Chip name written in the edge log")->capture_default_str();
  app.add_option("--line", line, "Line offset written in the edge log")->capture_default_str();
  app.add_flag("--expect", expect, "Also write out.log: the output frames a live run transmits");
  app.add_flag("--fd", fd, "Classical samples in CAN FD batch frames (can.ids.classical_batch)");
  app.add_option("--batch", batch, "Samples per FD batch frame (with --fd)")
      ->check(CLI::Range(1, protocol::kMaxBatchSamples))
      ->capture_default_str();
  app.add_option("--batch-age-us", batch_age_us, "LastSampleAge of the batch frames [us] (with --fd)")
      ->check(CLI::Range(0u, 65535u))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  config::DaemonConfig cfg;
  if (!app::load_config_or_report("qfusion-sim-record", config_path, cfg)) return 2;
  if (seed >= 0) cfg.sim.seed = static_cast<std::uint64_t>(seed);
  if (duration_opt->count() > 0) {
    if (!(std::isfinite(duration) && duration > 0.0)) {
      std::fprintf(stderr, "qfusion-sim-record: --duration %g: must be a duration > 0 s\n", duration);
      return 2;
    }
    cfg.sim.duration_s = duration;
  }
  sim::ScenarioConfig sc;
  std::string err;
  if (!config::scenario_config(cfg, sc, err)) {
    std::fprintf(stderr, "qfusion-sim-record: %s\n", err.c_str());
    return 2;
  }
  if (!(t_start >= 0.0 && t_start < 1e9)) {
    std::fprintf(stderr, "qfusion-sim-record: --t-start must be in [0, 1e9) s\n");
    return 2;
  }
  sc.t_start_ns = static_cast<hal::TimeNs>(t_start * 1e9);
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    std::fprintf(stderr, "qfusion-sim-record: cannot create %s: %s\n", dir.c_str(), std::strerror(errno));
    return 2;
  }
  const std::string can_path = dir + "/can.log", gpio_path = dir + "/gpio.log", out_path = dir + "/out.log";
  protocol::RecordingWriter w;
  if (!w.open(can_path, gpio_path, "", cfg.can.interface, err)) {
    std::fprintf(stderr, "qfusion-sim-record: %s\n", err.c_str());
    return 2;
  }
  sim::Scenario scen(sc);
  protocol::WireOptions wire;
  if (fd) {
    wire.batch = batch;
    wire.batch_age_us = batch_age_us;
  }
  const protocol::RecordStats st =
      protocol::record_events(scen, cfg.can.ids, cfg.trigger(), w, chip.c_str(), line, wire);
  if (!w.close(err)) {
    std::fprintf(stderr, "qfusion-sim-record: %s\n", err.c_str());
    return 2;
  }
  std::printf("recorded %" PRIu64 " frames to %s, %" PRIu64 " edges to %s\n", st.frames, can_path.c_str(), st.edges,
              gpio_path.c_str());

  if (expect) {
    protocol::Recording rec;
    std::vector<std::string> errors;
    if (!protocol::load_recording(can_path, gpio_path, rec, errors) || !errors.empty()) {
      std::fprintf(stderr, "qfusion-sim-record: cannot read back the recording\n");
      return 2;
    }
    protocol::RecordingWriter ow;
    if (!ow.open("", "", out_path, cfg.can.interface, err)) {
      std::fprintf(stderr, "qfusion-sim-record: %s\n", err.c_str());
      return 2;
    }
    protocol::Replayer rp(cfg.engine, cfg.can.ids, cfg.trigger());
    rp.set_frame_sink([&](hal::TimeNs t, const protocol::CanFrame& f) { ow.output(t, f); });
    rp.run(rec);
    if (!ow.close(err)) {
      std::fprintf(stderr, "qfusion-sim-record: %s\n", err.c_str());
      return 2;
    }
    std::printf("expected output: %" PRIu64 " fused frames, %" PRIu64 " status sets to %s\n", rp.fused_frames(),
                rp.status_sets(), out_path.c_str());
  }
  return 0;
}
