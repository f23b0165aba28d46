// qfusiond configuration, what is read: the example parses and runs on the
// sim backend, defaults (the engine's and the simulator's), values in every
// section, backend auto.
#include <catch2/catch.hpp>

#include <string>

#include "config_test_helpers.hpp"
#include "qfusion/config/daemon_config.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/sim/scenario.hpp"

using namespace qfusion;
using namespace qfusion::config::config_test;
using config::DaemonConfig;

TEST_CASE("the example config parses and describes a runnable sim session") {
  DaemonConfig c;
  const config::ConfigResult r = config::load_config_file(QFUSION_EXAMPLE_CONFIG, c);
  INFO(r.message());
  REQUIRE(r.ok);
  CHECK(c.backend == config::Backend::Sim);
  CHECK(c.can.interface == "vcan0");
  CHECK(c.can.ids.classical == 0x100);
  CHECK(c.can.ids.readout[0] == 0x110);
  CHECK(c.can.ids.readout[1] == 0x111);
  CHECK(c.can.ids.fused == 0x200);
  CHECK(c.can.ids.status == 0x210);
  CHECK(c.gpio.chip == "gpiochip0");
  CHECK(c.engine.atom.half_interrogation_s == 1e-3);
  // The example shows the defaults (qfusion preset).
  const core::EngineConfig d{};
  CHECK(c.engine.filter.estimate_scale_factor == d.filter.estimate_scale_factor);
  CHECK(c.engine.fringe.estimate == d.fringe.estimate);
  CHECK(c.engine.fringe.drift_sigma == d.fringe.drift_sigma);
  CHECK(c.engine.fringe.max_phase_sigma == d.fringe.max_phase_sigma);
  CHECK(c.engine.classical.timestamp_sigma_s == d.classical.timestamp_sigma_s);
  CHECK(c.engine.timing.trigger_sigma_s == d.timing.trigger_sigma_s);
  CHECK(core::validate(c.engine).ok);
  const protocol::TriggerConfig t = c.trigger();
  CHECK(t.cycle_ns == 1'000'000'000);
  CHECK(t.min_cycle_ns == 200'000'000);
  sim::ScenarioConfig sc;
  std::string err;
  REQUIRE(config::scenario_config(c, sc, err));
  CHECK(sim::validate(sc).ok);
  CHECK(sc.duration_s == 30.0);
}

TEST_CASE("an empty file gives the defaults") {
  DaemonConfig c;
  REQUIRE(parse("", c).ok);
  const core::EngineConfig d{};
  CHECK(c.engine.mode == d.mode);
  CHECK(c.engine.classical.rate_hz == d.classical.rate_hz);
  CHECK(c.backend == config::Backend::Sim);
  CHECK(c.gpio.min_cycle_s == d.timing.min_trigger_period_s);
  CHECK(c.realtime.sched_fifo_priority == 0);
  CHECK_FALSE(c.recording.enabled);
}

TEST_CASE("values are read into every section") {
  DaemonConfig c;
  const config::ConfigResult r = parse(R"(
backend = "linux"
[engine]
preset = "paper"
dual = "switch"
[engine.atom]
half_interrogation_s = 2e-3
channels = 2
phi0_rad = [0.1, 1.6]
[engine.quantum]
model = "projection"
[engine.classical]
rate_hz = 400
[engine.filter]
estimate_scale_factor = true
[engine.resolver]
paper_search_halfwidth = 2
[engine.timing]
min_trigger_period_s = 0.3
[can]
interface = "can1"
kernel_filter = false
hw_timestamps = false
[can.ids]
extended = true
classical = 0x18FF0100
readout = [0x18FF0110, 0x18FF0111]
fused = 0x18FF0200
status = 0x18FF0210
[gpio]
chip = "gpio-sim.0-node0"
line = "PD_TRIGGER"
cycle_s = 0.5
[loop]
hold_s = 0.001
duration_s = 10
[realtime]
sched_fifo_priority = 80
cpu = 1
mlockall = false
[paths]
state_dir = "/var/lib/qfusion"
checkpoint_period_s = 2.5
checkpoint_max_age_s = 600
[recording]
enabled = true
dir = "/tmp/rec"
outputs = false
[sim]
seed = 99
pacing = 0
)",
                                       c);
  INFO(r.message());
  REQUIRE(r.ok);
  CHECK(c.backend == config::Backend::Linux);
  CHECK(c.engine.mode == core::Mode::Paper);  // from the preset
  CHECK(c.engine.dual == core::DualCombine::Switch);
  CHECK(c.engine.atom.half_interrogation_s == 2e-3);
  CHECK(c.engine.atom.channels == 2);
  CHECK(c.engine.atom.phi0_rad[0] == 0.1);
  CHECK(c.engine.quantum.model == core::QuantumNoise::Projection);
  CHECK(c.engine.classical.rate_hz == 400.0);
  CHECK(c.engine.filter.estimate_scale_factor);
  CHECK(c.engine.resolver.paper_search_halfwidth == 2);
  CHECK(c.can.interface == "can1");
  CHECK_FALSE(c.can.kernel_filter);
  CHECK(c.can.ids.classical == (0x18FF0100u | protocol::kCanEffFlag));
  CHECK(c.can.ids.readout[1] == (0x18FF0111u | protocol::kCanEffFlag));
  CHECK(c.gpio.line_name == "PD_TRIGGER");
  CHECK(c.gpio.min_cycle_s == 0.3);  // follows engine.timing.min_trigger_period_s
  CHECK(c.gpio.cycle_s == 0.5);
  CHECK(c.loop.hold_s == 0.001);
  CHECK(c.realtime.sched_fifo_priority == 80);
  CHECK(c.realtime.cpu == 1);
  CHECK_FALSE(c.realtime.mlockall);
  CHECK(c.paths.state_dir == "/var/lib/qfusion");
  CHECK(c.paths.checkpoint_period_s == 2.5);
  CHECK(c.paths.checkpoint_max_age_s == 600.0);
  CHECK(c.recording.enabled);
  CHECK(c.recording.dir == "/tmp/rec");
  CHECK(c.sim.seed == 99);
  CHECK(c.sim.pacing == 0.0);
}

TEST_CASE("the fault-test and re-acquisition keys are read") {
  config::DaemonConfig c;
  const auto r = config::parse_config(
      "[engine.classical]\nmax_jump = 0.15\nstuck_samples = 20\n"
      "[engine.resolver]\nreacquire_after = 0\nreacquire_range = 0.1\n",
      c);
  REQUIRE(r.ok);
  CHECK(c.engine.classical.max_jump == 0.15);
  CHECK(c.engine.classical.stuck_samples == 20);
  CHECK(c.engine.resolver.reacquire_after == 0);
  CHECK(c.engine.resolver.reacquire_range == 0.1);
}

TEST_CASE("the prior-error and fringe-estimate keys are read") {
  // Every field each key sets, at a value that is not its default.
  config::DaemonConfig c;
  const auto r = config::parse_config(
      "[engine.classical]\ntimestamp_sigma_s = 2e-6\ngroup_delay_s = 4e-4\n"
      "[engine.timing]\ntrigger_sigma_s = 3e-6\n"
      "[engine.filter]\nestimate_scale_factor = false\n"
      "[engine.fringe]\nestimate = false\noffset_sigma0 = 0.04\ncontrast_sigma0 = 0.03\n"
      "rate_sigma0 = 2e-3\ndrift_sigma = 2e-4\nrate_drift_sigma = 3e-6\nmax_phase_sigma = 0.2\n",
      c);
  INFO(r.message());
  REQUIRE(r.ok);
  const core::EngineConfig d{};
  CHECK(d.classical.timestamp_sigma_s != 2e-6);
  CHECK(c.engine.classical.timestamp_sigma_s == 2e-6);
  CHECK(d.classical.group_delay_s != 4e-4);
  CHECK(c.engine.classical.group_delay_s == 4e-4);
  CHECK(d.timing.trigger_sigma_s != 3e-6);
  CHECK(c.engine.timing.trigger_sigma_s == 3e-6);
  CHECK(d.filter.estimate_scale_factor);
  CHECK_FALSE(c.engine.filter.estimate_scale_factor);
  CHECK(d.fringe.estimate);
  CHECK_FALSE(c.engine.fringe.estimate);
  const double want[] = {0.04, 0.03, 2e-3, 2e-4, 3e-6, 0.2};
  const double got[] = {c.engine.fringe.offset_sigma0, c.engine.fringe.contrast_sigma0, c.engine.fringe.rate_sigma0,
                        c.engine.fringe.drift_sigma,   c.engine.fringe.rate_drift_sigma, c.engine.fringe.max_phase_sigma};
  const double dflt[] = {d.fringe.offset_sigma0, d.fringe.contrast_sigma0, d.fringe.rate_sigma0,
                         d.fringe.drift_sigma,   d.fringe.rate_drift_sigma, d.fringe.max_phase_sigma};
  for (int i = 0; i < 6; ++i) {
    CHECK(dflt[i] != want[i]);
    CHECK(got[i] == want[i]);
  }
}

TEST_CASE("the presets set the scale-factor state and the fringe estimate, the keys override them") {
  config::DaemonConfig q, p, o;
  REQUIRE(config::parse_config("", q).ok);
  CHECK(q.engine.filter.estimate_scale_factor);
  CHECK(q.engine.fringe.estimate);
  REQUIRE(config::parse_config("[engine]\npreset = \"paper\"\n", p).ok);
  CHECK_FALSE(p.engine.filter.estimate_scale_factor);
  CHECK_FALSE(p.engine.fringe.estimate);
  REQUIRE(config::parse_config(
              "[engine]\npreset = \"paper\"\n[engine.filter]\nestimate_scale_factor = true\n"
              "[engine.fringe]\nestimate = true\n",
              o)
              .ok);
  CHECK(o.engine.filter.estimate_scale_factor);
  CHECK(o.engine.fringe.estimate);
}

TEST_CASE("backend auto follows can.interface") {
  DaemonConfig c;
  REQUIRE(parse("backend = \"auto\"\n", c).ok);
  CHECK(c.backend == config::Backend::Sim);
  REQUIRE(parse("backend = \"auto\"\n[can]\ninterface = \"can0\"\n", c).ok);
  CHECK(c.backend == config::Backend::Linux);
}

TEST_CASE("the daemon's defaults are the engine's and the simulator's") {
  const DaemonConfig c{};
  const sim::ScenarioConfig s{};
  CHECK(c.gpio.min_cycle_s == c.engine.timing.min_trigger_period_s);
  CHECK(c.sim.seed == s.seed);
  CHECK(c.sim.run_index == s.run_index);
  CHECK(c.sim.shot_period_s == s.atom.shot_period_s);
  CHECK(c.sim.trigger_offset_s == s.atom.trigger_offset_s);
  CHECK(c.sim.readout_latency_s == s.atom.readout_latency_s);
  CHECK(c.sim.truth_sigma_a == s.truth.sigma_a);
  CHECK(c.sim.truth_corner_hz == s.truth.corner_hz);
  CHECK(c.sim.const_bias == s.classical.const_bias);
  CHECK(c.sim.scale_factor == s.classical.scale_factor);
  // The scenario's sensors default to what the engine assumes.
  CHECK(s.classical.rate_hz == c.engine.classical.rate_hz);
  CHECK(s.classical.white_sigma == c.engine.classical.white_sigma);
  CHECK(s.classical.range == c.engine.classical.range);
  CHECK(s.classical.gm_sigma == c.engine.filter.gm_sigma);
  CHECK(s.classical.gm_tau_s == c.engine.filter.gm_tau_s);
  CHECK(s.atom.noise.detection_sigma == c.engine.quantum.detection_sigma);
  CHECK(s.atom.noise.paper_sigma == c.engine.quantum.paper_sigma);
}
