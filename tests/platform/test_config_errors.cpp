// qfusiond configuration, what is refused: every key's validation names the
// key (dotted) and its range, unknown keys and wrong types are refused, all
// problems are reported together, syntax errors give a line.
#include <catch2/catch.hpp>

#include <string>

#include "config_test_helpers.hpp"
#include "qfusion/config/daemon_config.hpp"

using namespace qfusion;
using namespace qfusion::config::config_test;
using config::DaemonConfig;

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
  expect_error("[engine.filter]\noutput_bias_tau_s = -1\n", "engine.filter.output_bias_tau_s");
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
  expect_error("[engine.timing]\ntrigger_sigma_s = -1e-6\n", "engine.timing.trigger_sigma_s", "0 .. 1 s");
  expect_error("[engine.timing]\ntrigger_sigma_s = \"x\"\n", "engine.timing.trigger_sigma_s", "a finite number");
  expect_error("[engine.classical]\ntimestamp_sigma_s = 2\n", "engine.classical.timestamp_sigma_s", "0 .. 1 s");
  expect_error("[engine.classical]\ntimestamp_sigma_s = nan\n", "engine.classical.timestamp_sigma_s");
  expect_error("[engine.classical]\ngroup_delay_s = -1e-3\n", "engine.classical.group_delay_s", "0 .. 0.1 s");
  expect_error("[engine.classical]\ngroup_delay_s = 0.2\n", "engine.classical.group_delay_s", "0 .. 0.1 s");
  expect_error("[engine.fringe]\nestimate = 1\n", "engine.fringe.estimate", "true or false");
  expect_error("[engine.fringe]\noffset_sigma0 = 0\n", "engine.fringe.offset_sigma0", "> 0 and <= 1");
  expect_error("[engine.fringe]\ncontrast_sigma0 = 1.5\n", "engine.fringe.contrast_sigma0", "> 0 and <= 1");
  expect_error("[engine.fringe]\nrate_sigma0 = -1\n", "engine.fringe.rate_sigma0", "0 .. 1 per s");
  expect_error("[engine.fringe]\ndrift_sigma = 2\n", "engine.fringe.drift_sigma", "0 .. 1 per sqrt(s)");
  expect_error("[engine.fringe]\nrate_drift_sigma = -1e-9\n", "engine.fringe.rate_drift_sigma", "0 .. 1 per s^1.5");
  expect_error("[engine.fringe]\nmax_phase_sigma = 0\n", "engine.fringe.max_phase_sigma", "> 0 and <= 3 rad");
  expect_error("[engine.fringe]\nmax_phase_sigma = inf\n", "engine.fringe.max_phase_sigma");
  expect_error("[engine.fringe]\nsigma = 1\n", "unknown key 'engine.fringe.sigma'");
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
