// qfusiond configuration: the example parses and runs on the sim backend,
// defaults, every key's validation names the key (dotted) and its range,
// unknown keys and wrong types are refused, syntax errors give a line.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/sim/scenario.hpp"

using namespace qfusion;
using config::DaemonConfig;

namespace {

config::ConfigResult parse(const std::string& text, DaemonConfig& c) { return config::parse_config(text, c, "test.toml"); }

// Parses `text`, expects failure, and that some error starts with `key`.
void expect_error(const std::string& text, const std::string& key, const std::string& also = "") {
  DaemonConfig c;
  const config::ConfigResult r = parse(text, c);
  INFO("config:\n" << text << "\nerrors:\n" << r.message());
  REQUIRE_FALSE(r.ok);
  bool found = false;
  for (const auto& e : r.errors) {
    if (e.rfind(key, 0) == 0 && (also.empty() || e.find(also) != std::string::npos)) found = true;
  }
  CHECK(found);
}

}  // namespace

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

TEST_CASE("backend auto follows can.interface") {
  DaemonConfig c;
  REQUIRE(parse("backend = \"auto\"\n", c).ok);
  CHECK(c.backend == config::Backend::Sim);
  REQUIRE(parse("backend = \"auto\"\n[can]\ninterface = \"can0\"\n", c).ok);
  CHECK(c.backend == config::Backend::Linux);
}

TEST_CASE("every engine key is validated under its dotted name") {
  // core::validate's ranges, reported as engine.<field>.
  expect_error("[engine.atom]\nhalf_interrogation_s = 20\n", "engine.atom.half_interrogation_s = 20", "10 s");
  expect_error("[engine.atom]\nhalf_interrogation_s = 0\n", "engine.atom.half_interrogation_s");
  expect_error("[engine.atom]\nwavelength_m = 1\n", "engine.atom.wavelength_m");
  expect_error("[engine.atom]\nchannels = 3\n", "engine.atom.channels", "1 or 2");
  expect_error("[engine.atom]\nphi0_rad = [9.0]\n", "engine.atom.phi0_rad[0]");
  expect_error("[engine.atom]\nphi0_rad = [0.0, -9.0]\n", "engine.atom.phi0_rad[1]");
  expect_error("[engine.atom]\nphi0_rad = [0.0, 1.0, 2.0]\n", "engine.atom.phi0_rad");
  expect_error("[engine.atom]\nphi0_rad = [\"x\"]\n", "engine.atom.phi0_rad");
  expect_error("[engine.atom]\ncontrast = 0\n", "engine.atom.contrast");
  expect_error("[engine.atom]\noffset = 1.5\n", "engine.atom.offset");
  expect_error("[engine.atom]\natoms_nominal = 0\n", "engine.atom.atoms_nominal");
  expect_error("[engine.quantum]\nmodel = \"magic\"\n", "engine.quantum.model", "acceleration");
  expect_error("[engine.quantum]\nsigma_choice = 3\n", "engine.quantum.sigma_choice");
  expect_error("[engine.quantum]\npaper_sigma = -1\n", "engine.quantum.paper_sigma");
  expect_error("[engine.quantum]\nmodel = \"detection\"\ndetection_sigma = 0\n", "engine.quantum.detection_sigma");
  expect_error("[engine.classical]\nrate_hz = 0\n", "engine.classical.rate_hz");
  expect_error("[engine.classical]\nwhite_sigma = -1\n", "engine.classical.white_sigma");
  expect_error("[engine.classical]\nrange = 3000\n", "engine.classical.range", "2000");
  expect_error("[engine.classical]\nmax_gap_s = 0.001\n", "engine.classical.max_gap_s");
  expect_error("[engine.classical]\nprediction_sigma = 5\n", "engine.classical.prediction_sigma");
  expect_error("[engine.filter]\nconst_bias_sigma0 = 0\n", "engine.filter.const_bias_sigma0");
  expect_error("[engine.filter]\ngm_sigma = -1\n", "engine.filter.gm_sigma");
  expect_error("[engine.filter]\ngm_tau_s = 0\n", "engine.filter.gm_tau_s");
  expect_error("[engine.filter]\nestimate_scale_factor = 1\n", "engine.filter.estimate_scale_factor", "true or false");
  expect_error("[engine.filter]\nscale_factor_sigma0 = 2\n", "engine.filter.scale_factor_sigma0");
  expect_error("[engine.filter]\ninnovation_gate_sigma = 1000\n", "engine.filter.innovation_gate_sigma");
  expect_error("[engine.filter]\nconverged_sigma = 0\n", "engine.filter.converged_sigma");
  expect_error("[engine.resolver]\nmax_p_wrong = 0.7\n", "engine.resolver.max_p_wrong");
  expect_error("[engine.resolver]\nresidual_sigma = 0\n", "engine.resolver.residual_sigma");
  expect_error("[engine.resolver]\nmin_slope = 1\n", "engine.resolver.min_slope");
  expect_error("[engine.resolver]\npaper_search_halfwidth = 9\n", "engine.resolver.paper_search_halfwidth");
  expect_error("[engine.resolver]\npaper_search_halfwidth = 1.5\n", "engine.resolver.paper_search_halfwidth", "integer");
  // fuzz_config finding 4: one id for both readout channels.
  expect_error("[engine.atom]\nchannels = 2\n[can.ids]\nreadout = [0x110, 0x110]\n", "can.ids.readout", "differ");
  expect_error("[can.ids]\nreadout = [0x120, 0x120]\n", "can.ids.readout", "differ");
  expect_error("[engine.classical]\nmax_jump = -1\n", "engine.classical.max_jump");
  expect_error("[engine.classical]\nstuck_samples = -2\n", "engine.classical.stuck_samples");
  expect_error("[engine.resolver]\nreacquire_after = 2\n", "engine.resolver.reacquire_after");
  expect_error("[engine.resolver]\nreacquire_range = 0\n", "engine.resolver.reacquire_range");
  expect_error("[engine.timing]\nreadout_timeout_s = 0\n", "engine.timing.readout_timeout_s");
  expect_error("[engine.timing]\nmin_trigger_period_s = -1\n", "engine.timing.min_trigger_period_s");
  expect_error("[engine.timing]\nmax_readout_latency_s = 0.001\n", "engine.timing.max_readout_latency_s");
  expect_error("[engine.timing]\naiding_timeout_s = 0\n", "engine.timing.aiding_timeout_s");
  expect_error("[engine]\nmode = \"fast\"\n", "engine.mode");
  expect_error("[engine]\ndual = true\n", "engine.dual");
  expect_error("[engine]\npreset = \"other\"\n", "engine.preset");
  expect_error("[engine.timing]\nreadout_timeout_s = nan\n", "engine.timing.readout_timeout_s");
  expect_error("[engine.atom]\ncontrast = inf\n", "engine.atom.contrast");
}

TEST_CASE("every platform key is validated under its dotted name") {
  expect_error("backend = \"windows\"\n", "backend", "linux");
  expect_error("[can]\ninterface = \"\"\n", "can.interface");
  expect_error("[can]\ninterface = \"averyveryverylongname\"\n", "can.interface");
  expect_error("[can]\ninterface = \"can 0\"\n", "can.interface");
  expect_error("[can]\ninterface = 5\n", "can.interface", "string");
  expect_error("[can]\nkernel_filter = \"yes\"\n", "can.kernel_filter");
  expect_error("[can]\nhw_timestamps = 0\n", "can.hw_timestamps");
  expect_error("[can.ids]\nclassical = 0x800\n", "can.ids.classical", "0x7FF");
  expect_error("[can.ids]\nclassical = -1\n", "can.ids.classical");
  expect_error("[can.ids]\nextended = true\nclassical = 0x20000000\n", "can.ids.classical", "0x1FFFFFFF");
  expect_error("[can.ids]\nreadout = [0x110, 0x111, 0x112]\n", "can.ids.readout");
  expect_error("[can.ids]\nreadout = [0x900]\n", "can.ids.readout");
  expect_error("[can.ids]\nreadout = 0x110\n", "can.ids.readout");
  expect_error("[can.ids]\nfused = 0x1000\n", "can.ids.fused");
  expect_error("[can.ids]\nstatus = \"0x210\"\n", "can.ids.status", "integer");
  expect_error("[can.ids]\nfused = 0x100\n", "can.ids", "different");
  expect_error("[can.ids]\nextended = 1\n", "can.ids.extended");
  expect_error("[engine.atom]\nchannels = 2\n[can.ids]\nreadout = [0x110]\n", "can.ids.readout", "two");
  expect_error("[gpio]\nenabled = \"no\"\n", "gpio.enabled");
  expect_error("[gpio]\nchip = \"\"\n", "gpio.chip");
  expect_error("[gpio]\nline = -1\n", "gpio.line");
  expect_error("[gpio]\nline = 1.5\n", "gpio.line");
  expect_error("[gpio]\nline = \"\"\n", "gpio.line");
  expect_error("[gpio]\nmin_cycle_s = -0.1\n", "gpio.min_cycle_s", "60");
  expect_error("[gpio]\nmin_cycle_s = 2\ncycle_s = 1\n", "gpio.min_cycle_s", "gpio.cycle_s");
  expect_error("[gpio]\ncycle_s = 5000\n", "gpio.cycle_s");
  expect_error("[gpio]\nmissing_factor = 1\n", "gpio.missing_factor");
  expect_error("[loop]\nhold_s = 2\n", "loop.hold_s");
  expect_error("[loop]\ntick_s = 0\n", "loop.tick_s");
  expect_error("[loop]\ninput_timeout_s = 0\n", "loop.input_timeout_s");
  expect_error("[loop]\nduration_s = -1\n", "loop.duration_s");
  expect_error("[realtime]\nsched_fifo_priority = 100\n", "realtime.sched_fifo_priority", "99");
  expect_error("[realtime]\ncpu = -2\n", "realtime.cpu");
  expect_error("[realtime]\nmlockall = \"true\"\n", "realtime.mlockall");
  expect_error("[realtime]\nprefault_stack_kb = 1e6\n", "realtime.prefault_stack_kb");
  expect_error("[paths]\nstate_dir = 3\n", "paths.state_dir");
  expect_error("[paths]\nlog_dir = false\n", "paths.log_dir");
  expect_error("[paths]\ncheckpoint_period_s = 0\n", "paths.checkpoint_period_s", "0.01 .. 86400 s");
  expect_error("[paths]\ncheckpoint_period_s = \"10\"\n", "paths.checkpoint_period_s");
  expect_error("[paths]\ncheckpoint_max_age_s = 0.5\n", "paths.checkpoint_max_age_s", "1 .. 1e9 s");
  expect_error("[recording]\nenabled = 1\n", "recording.enabled");
  expect_error("[recording]\ndir = \"\"\n", "recording.dir");
  expect_error("[recording]\noutputs = \"x\"\n", "recording.outputs");
  expect_error("[sim]\nseed = -1\n", "sim.seed");
  expect_error("[sim]\nrun_index = 1.5\n", "sim.run_index");
  expect_error("[sim]\nduration_s = 0\n", "sim.duration_s");
  expect_error("[sim]\npacing = -1\n", "sim.pacing");
  expect_error("[sim]\nshot_period_s = 0.001\n", "sim.shot_period_s", "2 * engine.atom.half_interrogation_s");
  expect_error("[sim]\ntrigger_offset_s = 0.9999\n", "sim.trigger_offset_s");
  expect_error("[sim]\nreadout_latency_s = 11\n", "sim.readout_latency_s");
  expect_error("[sim]\ntruth_sigma_a = -1\n", "sim.truth_sigma_a");
  expect_error("[sim]\ntruth_corner_hz = 50\n", "sim.truth_corner_hz", "rate_hz / 20");
  expect_error("[sim]\nconst_bias = 3000\n", "sim.const_bias");
  expect_error("[sim]\nscale_factor = 0.6\n", "sim.scale_factor");
}

TEST_CASE("unknown keys and tables are refused, by dotted name") {
  expect_error("bakend = \"sim\"\n", "unknown key 'bakend'");
  expect_error("[engine.atom]\nhalf_interogation_s = 1e-3\n", "unknown key 'engine.atom.half_interogation_s'",
               "half_interrogation_s");
  expect_error("[engine.nav]\nx = 1\n", "unknown key 'engine.nav'");
  expect_error("[can.ids]\nerror = 0x80\n", "unknown key 'can.ids.error'");
  expect_error("[gpio]\nedge = \"rising\"\n", "unknown key 'gpio.edge'");
  expect_error("[sim]\nseeds = 3\n", "unknown key 'sim.seeds'");
  expect_error("[extra]\n", "unknown key 'extra'");
  expect_error("engine = 5\n", "engine", "table");
}

TEST_CASE("all problems are reported together, syntax errors with a line") {
  DaemonConfig c;
  c.can.interface = "untouched";
  config::ConfigResult r = parse("[realtime]\ncpu = -5\n[loop]\ntick_s = 0\n[sim]\nfoo = 1\n", c);
  REQUIRE_FALSE(r.ok);
  CHECK(r.errors.size() == 3);
  CHECK(c.can.interface == "untouched");  // not written on failure
  r = parse("[can\ninterface = \"vcan0\"\n", c);
  REQUIRE_FALSE(r.ok);
  REQUIRE(r.errors.size() == 1);
  CHECK(r.errors[0].rfind("test.toml:1:", 0) == 0);
  CHECK(r.errors[0].find("syntax") != std::string::npos);
  r = parse("a = 1\na = 2\n", c);
  REQUIRE_FALSE(r.ok);
  CHECK(r.errors[0].rfind("test.toml:2:", 0) == 0);
  r = config::load_config_file("/nonexistent/qfusiond.toml", c);
  REQUIRE_FALSE(r.ok);
  CHECK(r.errors[0].find("/nonexistent/qfusiond.toml") != std::string::npos);
  // Error messages carry the line of the offending value.
  r = parse("\n\n[loop]\ntick_s = 0\n", c);
  REQUIRE_FALSE(r.ok);
  CHECK(r.errors[0].find("(line 4)") != std::string::npos);
}

namespace {

// The errors of `text` (which must fail), exactly.
std::vector<std::string> errors_of(const std::string& text) {
  DaemonConfig c;
  const config::ConfigResult r = parse(text, c);
  REQUIRE_FALSE(r.ok);
  return r.errors;
}

}  // namespace

TEST_CASE("enum keys read every canonical name (core/names.hpp)") {
  for (const auto& n : core::EnumNames<core::Mode>::names) {
    DaemonConfig c;
    REQUIRE(parse(std::string("[engine]\nmode = \"") + n.name + "\"\n", c).ok);
    CHECK(c.engine.mode == n.value);
  }
  for (const auto& n : core::EnumNames<core::DualCombine>::names) {
    DaemonConfig c;
    REQUIRE(parse(std::string("[engine]\ndual = \"") + n.name + "\"\n", c).ok);
    CHECK(c.engine.dual == n.value);
  }
  for (const auto& n : core::EnumNames<core::QuantumNoise>::names) {
    DaemonConfig c;
    // detection needs a sigma; the others ignore it.
    REQUIRE(parse(std::string("[engine.quantum]\nmodel = \"") + n.name + "\"\ndetection_sigma = 0.01\n", c).ok);
    CHECK(c.engine.quantum.model == n.value);
  }
  for (const auto& n : core::EnumNames<core::SigmaChoice>::names) {
    DaemonConfig c;
    REQUIRE(parse(std::string("[engine.quantum]\nsigma_choice = \"") + n.name + "\"\n", c).ok);
    CHECK(c.engine.quantum.sigma_choice == n.value);
  }
  for (const auto& n : config::kBackendNames) {
    DaemonConfig c;
    REQUIRE(parse(std::string("backend = \"") + n.name + "\"\n", c).ok);
    CHECK(c.backend == n.value);
    CHECK(std::string(config::to_string(n.value)) == n.name);
  }
}

TEST_CASE("the old spelling quantum.model = \"acceleration\" is still read") {
  DaemonConfig c;
  c.engine.quantum.model = core::QuantumNoise::Detection;
  const config::ConfigResult r = parse("[engine.quantum]\nmodel = \"acceleration\"\n", c);
  INFO(r.message());
  REQUIRE(r.ok);
  CHECK(c.engine.quantum.model == core::QuantumNoise::Acceleration);
  DaemonConfig d;
  REQUIRE(parse("[engine.quantum]\nmodel = \"accel\"\n", d).ok);
  CHECK(d.engine.quantum.model == core::QuantumNoise::Acceleration);
}

TEST_CASE("an unknown enum name is refused with the valid names listed") {
  CHECK(errors_of("[engine.quantum]\nmodel = \"magic\"\n") ==
        std::vector<std::string>{"engine.quantum.model = \"magic\": must be \"accel\", \"projection\" or \"detection\" "
                                 "(also read: \"acceleration\" for \"accel\") (line 2)"});
  // The keys without an alias give the messages they always gave.
  CHECK(errors_of("[engine]\nmode = \"fast\"\n") ==
        std::vector<std::string>{"engine.mode = \"fast\": must be \"paper\" or \"qfusion\" (line 2)"});
  CHECK(errors_of("[engine]\ndual = \"both\"\n") ==
        std::vector<std::string>{"engine.dual = \"both\": must be \"switch\" or \"weighted\" (line 2)"});
  CHECK(errors_of("[engine.quantum]\nsigma_choice = 3\n") ==
        std::vector<std::string>{"engine.quantum.sigma_choice: must be a string: \"formula\" or \"paper\", got an "
                                 "integer (line 2)"});
  CHECK(errors_of("backend = \"can\"\n") ==
        std::vector<std::string>{"backend = \"can\": must be \"linux\", \"sim\" or \"auto\" (linux when "
                                 "can.interface is set, else sim) (line 1)"});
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
