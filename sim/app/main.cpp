// qfusion-sim: the simulated backend's command-line tool.
//
//   qfusion-sim run [options]   one scenario through core::Engine, side by side
//                               with a classical-only navigation, scored
//                               against the truth (docs/simulation.md); the
//                               scenario from flags or a file (--config,
//                               scenario_file.hpp, docs/scenarios.md).
//   qfusion-sim draws [options] the Figs 3/4 single-shot draw study (cmd_draws.cpp).
//   qfusion-sim allan [options] the static Allan deviation study (cmd_allan.cpp).
//   qfusion-sim faults [options] the fault campaign (cmd_faults.cpp, docs/faults.md).
//
// Exit codes: 0 ok, 1 run-time failure (e.g. a write error), 2 bad arguments
// or configuration.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <exception>
#include <memory>
#include <optional>
#include <string>

#include "cmd_faults.hpp"
#include "cmd_montecarlo.hpp"
#include "cmd_sweep.hpp"
#include "cmd_results.hpp"
#include "csv_writer.hpp"
#include "enum_options.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/scenario.hpp"
#include "qfusion/smoother/smoothed_csv.hpp"
#include "report.hpp"
#include "scenario_file.hpp"

namespace {

using namespace qfusion;

constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;

struct RunArgs {
  std::string mode = core::to_string(core::EngineConfig{}.mode);
  std::string noise = core::to_string(sim::AtomSensorConfig{}.noise.model);
  std::string sigma = core::to_string(sim::AtomSensorConfig{}.noise.sigma_choice);
  std::string dual;  // empty: the mode's default
  std::uint64_t seed = 1;
  std::uint64_t run_index = 0;
  double duration = sim::ScenarioConfig{}.duration_s;
  int channels = 1;
  double scale_factor_ppm = 0.0;
  // Set only by --estimate-scale-factor / --no-estimate-scale-factor;
  // otherwise the mode's own default (qfusion: on; paper: off, paper_config()).
  std::optional<bool> estimate_scale_factor;
  double output_bias_tau_s = -1.0;  // < 0: the engine's default
  double sigma_a = sim::GaussMarkovTruthConfig{}.sigma_a;
  double corner_hz = sim::GaussMarkovTruthConfig{}.corner_hz;
  double detection_sigma = sim::AtomSensorConfig{}.noise.detection_sigma;
  double classical_rate = sim::ClassicalSensorConfig{}.rate_hz;
  std::string csv;
  std::uint64_t csv_every = 1;
  std::string smooth;  // the smoothed time series (rts_smoother.hpp)
  bool quiet = false;
  bool progress = false;
  std::string config;  // a scenario file; the flags given explicitly win
  bool print_config = false;
  sim::app::ScenarioOverrides given;  // the flags given, for --config
};

// A single updating progress line on stderr, shown only once the run has
// taken more than a second of wall time.
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled), start_(Clock::now()), last_(start_) {}

  void update(double fraction) {
    if (!enabled_) return;
    const auto now = Clock::now();
    const double elapsed = seconds(now - start_);
    if (elapsed < 1.0 || (shown_ && seconds(now - last_) < 0.25 && fraction < 1.0)) return;
    last_ = now;
    shown_ = true;
    const double eta = fraction > 0.0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
    std::fprintf(stderr, "\rqfusion-sim run: %5.1f%%  elapsed %.0f s  ETA %.0f s   ", 100.0 * fraction, elapsed, eta);
    std::fflush(stderr);
  }

  void finish() {
    if (shown_) {
      std::fprintf(stderr, "\r%60s\r", "");
      std::fflush(stderr);
    }
  }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
  bool enabled_ = false;
  bool shown_ = false;
  Clock::time_point start_;
  Clock::time_point last_;
};

class AppObserver final : public sim::RunObserver {
 public:
  AppObserver(sim::app::CsvObserver* csv, smoother::SessionRecorder* smooth, Progress& progress)
      : csv_(csv), smooth_(smooth), progress_(progress) {}
  void on_sample(const sim::SampleRecord& r) override {
    if (csv_ != nullptr) csv_->on_sample(r);
    if (smooth_ != nullptr && r.fused != nullptr && r.truth != nullptr) {
      // The truth rides along to the smoothed CSV (a_true, v_true, p_true).
      const double truth[3] = {r.truth->a, r.truth->v, r.truth->p};
      const hal::FusedOutput& o = *r.fused;
      smooth_->on_sample(o.t, o.accel * (1.0 + o.scale_factor) + o.bias, truth, 3);
    }
  }
  void on_shot(const sim::ShotRecord& r) override {
    if (csv_ != nullptr) csv_->on_shot(r);
  }
  void on_progress(double f) override { progress_.update(f); }

 private:
  sim::app::CsvObserver* csv_;
  smoother::SessionRecorder* smooth_;
  Progress& progress_;
};

std::string fmt_value(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

int usage_error(const std::string& what) {
  std::fprintf(stderr, "qfusion-sim run: %s\n", what.c_str());
  return kExitUsage;
}

// The scenario and the engine from the flags alone.
int flags_scenario(const RunArgs& a, sim::ScenarioConfig& sc, core::EngineConfig& ec) {
  sc.seed = a.seed;
  sc.run_index = a.run_index;
  sc.duration_s = a.duration;
  sc.truth.sigma_a = a.sigma_a;
  sc.truth.corner_hz = a.corner_hz;
  sc.classical.scale_factor = a.scale_factor_ppm * 1e-6;
  // The same sensor at another rate: white noise at constant density.
  if (a.classical_rate != sc.classical.rate_hz) sim::set_classical_rate(sc.classical, a.classical_rate);
  sc.atom.atom.channels = a.channels;
  sc.atom.noise.model = sim::app::enum_of<core::QuantumNoise>(a.noise);
  sc.atom.noise.sigma_choice = sim::app::enum_of<core::SigmaChoice>(a.sigma);
  sc.atom.noise.detection_sigma = a.detection_sigma;

  const sim::ScenarioError se = sim::validate(sc);
  if (!se.ok) {
    return usage_error(std::string("invalid scenario: ") + se.field + " must be " + se.rule + " (got " +
                       fmt_value(se.value) + ")");
  }

  core::EngineConfig base =
      sim::app::enum_of<core::Mode>(a.mode) == core::Mode::Paper ? core::paper_config() : core::EngineConfig{};
  if (!a.dual.empty()) base.dual = sim::app::enum_of<core::DualCombine>(a.dual);
  if (a.estimate_scale_factor) base.filter.estimate_scale_factor = *a.estimate_scale_factor;
  if (a.output_bias_tau_s >= 0.0) base.filter.output_bias_tau_s = a.output_bias_tau_s;
  ec = sim::engine_config(sc, base);
  const core::ConfigError ce = core::validate(ec);
  if (!ce.ok) {
    return usage_error(std::string("invalid engine configuration: ") + ce.field + " must be " + ce.rule +
                       " (got " + fmt_value(ce.value) + ")");
  }
  return 0;
}

int cmd_run(const RunArgs& a) {
  sim::ScenarioConfig sc{};
  core::EngineConfig ec{};
  std::unique_ptr<sim::Scenario> profiled;  // a file's sled or vibration truth
  if (a.config.empty()) {
    if (a.print_config) return usage_error("--print-config needs --config FILE");
    if (const int rc = flags_scenario(a, sc, ec); rc != 0) return rc;
  } else {
    sim::app::ScenarioFile f;
    std::string err;
    if (!sim::app::load_scenario(a.config, a.given, f, err)) return usage_error(a.config + ":\n" + err);
    if (a.print_config) {
      sim::app::print_scenario(stdout, f);
      return 0;
    }
    sc = f.scenario_case.scenario;
    ec = f.scenario_case.engine;
    if (f.scenario_case.profile != sim::ProfileKind::GaussMarkov) {
      profiled = sim::make_scenario(f.scenario_case, sc.run_index);
    }
  }

  std::unique_ptr<sim::app::CsvObserver> csv;
  if (!a.csv.empty()) {
    try {
      csv = std::make_unique<sim::app::CsvObserver>(a.csv, a.csv_every, sc.atom.atom.channels, sc.t_start_ns);
    } catch (const std::exception& e) {
      return usage_error(std::string("--csv: ") + e.what());
    }
  }

  std::unique_ptr<smoother::SessionRecorder> recorder;
  smoother::SmoothedCsv smoothed;
  if (!a.smooth.empty()) {
    std::string err;
    recorder = std::make_unique<smoother::SessionRecorder>();
    smoother::SmoothedCsvFormat fmt;
    fmt.seconds = true;
    fmt.t_origin_ns = sc.t_start_ns;
    fmt.every = a.csv_every;
    fmt.extra_names = {"a_true", "v_true", "p_true"};
    if (!recorder->open(err, 3) || !smoothed.open(a.smooth, fmt, err)) return usage_error("--smooth: " + err);
  }

  if (!a.quiet) sim::app::print_header(stdout, sc, ec);
  std::fflush(stdout);
  Progress progress(a.progress || (!a.quiet && isatty(STDERR_FILENO) != 0));
  AppObserver obs(csv.get(), recorder.get(), progress);
  sim::RunOptions opt{};
  opt.observer = &obs;
  opt.filter_observer = recorder.get();
  const sim::RunResult r = profiled ? sim::run_scenario(*profiled, ec, opt) : sim::run_scenario(sc, ec, opt);
  progress.finish();
  if (csv) csv->flush();
  if (!r.engine_configured) {
    std::fprintf(stderr, "qfusion-sim run: the engine refused its configuration\n");
    return kExitUsage;
  }
  if (recorder) {
    Progress smooth_progress(a.progress || (!a.quiet && isatty(STDERR_FILENO) != 0));
    const smoother::SmoothResult sr = smoother::smooth_session(
        *recorder, smoother::smoother_config(ec), smoothed, [&](double f) { smooth_progress.update(f); });
    smooth_progress.finish();
    std::string err;
    if (!sr.ok) {
      std::fprintf(stderr, "qfusion-sim run: --smooth: %s\n", sr.error.c_str());
      return kExitRuntime;
    }
    if (!smoothed.close(err)) {
      std::fprintf(stderr, "qfusion-sim run: --smooth: %s\n", err.c_str());
      return kExitRuntime;
    }
    if (!a.quiet) {
      std::printf("smoothed: %" PRIu64 " samples over %" PRIu64 " accepted shots -> %s\n", sr.samples, sr.nodes,
                  a.smooth.c_str());
    }
  }
  if (!a.quiet) {
    sim::app::print_errors(stdout, r, sc.classical.rate_hz);
    sim::app::print_fringes(stdout, r);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"qfusion-sim: simulated backend of qfusion (classical + atom accelerometer fusion)"};
  app.require_subcommand(1);
  RunArgs a;
  CLI::App* run = app.add_subcommand("run", "Run one simulated scenario through the engine and a classical-only navigation");
  run->add_option("--mode", a.mode, "Fusion method: the paper's as written, or qfusion's")
      ->check(sim::app::is_name_of<core::Mode>())
      ->capture_default_str();
  run->add_option("--noise", a.noise, "Quantum noise model: accel (paper eq 3.2), projection (binomial), detection")
      ->check(sim::app::is_name_of<core::QuantumNoise>())
      ->capture_default_str();
  run->add_option("--sigma", a.sigma, "sigma_q of the accel model: formula 1/(k_eff T^2 sqrt N) or the paper's 3.1e-4")
      ->check(sim::app::is_name_of<core::SigmaChoice>())
      ->capture_default_str();
  run->add_option("--seed", a.seed, "Campaign seed")->capture_default_str();
  run->add_option("--run-index", a.run_index, "Run index within the campaign (Monte Carlo)")->capture_default_str();
  run->add_option("--duration", a.duration, "Simulated duration [s]")
      ->check(CLI::Range(1e-3, 1e8))
      ->capture_default_str();
  run->add_option("--channels", a.channels, "Interferometers: 1, or 2 in quadrature (phi0 = 0, pi/2)")
      ->check(CLI::IsMember({1, 2}))
      ->capture_default_str();
  run->add_option("--dual", a.dual, "Combining two channels: switch (paper) or weighted [default: the mode's]")
      ->check(sim::app::is_name_of<core::DualCombine>());
  run->add_option("--scale-factor-ppm", a.scale_factor_ppm, "Classical scale-factor error [ppm]")
      ->check(CLI::Range(-1e5, 1e5))
      ->capture_default_str();
  bool estimate_sf = false;
  CLI::Option* estimate_sf_opt =
      run->add_flag("--estimate-scale-factor,!--no-estimate-scale-factor", estimate_sf,
                    "The scale-factor state in the filter, on or off [default: the mode's: qfusion on, paper off]");
  run->add_option("--output-bias-tau", a.output_bias_tau_s,
                  "filter.output_bias_tau_s [s], 0 = off (qfusion mode) [default: the engine's]")
      ->check(CLI::Range(0.0, 1e6));
  run->add_option("--sigma-a", a.sigma_a, "Truth: stationary sigma of the specific force [m/s^2]")
      ->check(CLI::Range(0.0, 1e4))
      ->capture_default_str();
  run->add_option("--corner-hz", a.corner_hz, "Truth: corner frequency f_c of the specific force [Hz]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  run->add_option("--detection-sigma", a.detection_sigma, "Detection model: sigma of the noise on S/N")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  run->add_option("--classical-rate", a.classical_rate,
                  "Classical sample rate [Hz]: the same sensor, its white noise at constant density "
                  "(sigma per sample x sqrt(rate / 200))")
      ->check(CLI::Range(sim::kMinClassicalRateHz, sim::kMaxClassicalRateHz))
      ->capture_default_str();
  run->add_option("--csv", a.csv, "Write the time series to FILE and the shots to FILE.shots.csv");
  run->add_option("--smooth", a.smooth,
                  "Smooth the whole run afterwards (fixed-interval RTS) and write the smoothed time series to FILE");
  run->add_option("--csv-every", a.csv_every, "Write every N-th classical sample to the time series (--csv, --smooth)")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40))
      ->capture_default_str();
  run->add_flag("--quiet", a.quiet, "Print nothing on success (errors still go to stderr; --progress still shows)");
  run->add_flag("--progress", a.progress, "Show progress on stderr even when it is not a terminal");
  run->add_option("--config", a.config,
                  "Scenario file (qfusiond's TOML: [engine] sensors, [sim] run, truth and true errors; "
                  "docs/scenarios.md); flags given explicitly on the command line win over the file");
  run->add_flag("--print-config", a.print_config,
                "With --config: print the resolved scenario in datasheet and model units and exit");

  const sim::app::Subcommand draws = sim::app::add_draws_command(app);
  const sim::app::Subcommand allan = sim::app::add_allan_command(app);
  const sim::app::MontecarloCommand montecarlo = sim::app::add_montecarlo_command(app);
  const sim::app::Subcommand faults = sim::app::add_faults_command(app);
  const sim::app::Subcommand sweep = sim::app::add_sweep_command(app);
  const sim::app::Subcommand merge = sim::app::add_merge_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }
  try {
    if (run->parsed()) {
      if (estimate_sf_opt->count() > 0) a.estimate_scale_factor = estimate_sf;  // the last one given
      a.given.estimate_scale_factor = a.estimate_scale_factor;
      auto given = [run](const char* flag) { return run->get_option(flag)->count() > 0; };
      if (given("--mode")) a.given.mode = a.mode;
      if (given("--noise")) a.given.noise = a.noise;
      if (given("--sigma")) a.given.sigma = a.sigma;
      if (given("--dual")) a.given.dual = a.dual;
      if (given("--seed")) a.given.seed = a.seed;
      if (given("--run-index")) a.given.run_index = a.run_index;
      if (given("--duration")) a.given.duration_s = a.duration;
      if (given("--channels")) a.given.channels = a.channels;
      if (given("--scale-factor-ppm")) a.given.scale_factor_ppm = a.scale_factor_ppm;
      if (given("--output-bias-tau")) a.given.output_bias_tau_s = a.output_bias_tau_s;
      if (given("--sigma-a")) a.given.sigma_a = a.sigma_a;
      if (given("--corner-hz")) a.given.corner_hz = a.corner_hz;
      if (given("--detection-sigma")) a.given.detection_sigma = a.detection_sigma;
      if (given("--classical-rate")) a.given.classical_rate_hz = a.classical_rate;
      return cmd_run(a);
    }
    if (draws.cmd->parsed()) return draws.run();
    if (allan.cmd->parsed()) return allan.run();
    if (montecarlo.cmd->parsed()) return montecarlo.run();
    if (faults.cmd->parsed()) return faults.run();
    if (sweep.cmd->parsed()) return sweep.run();
    if (merge.cmd->parsed()) return merge.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qfusion-sim: %s\n", e.what());
    return kExitRuntime;
  }
  return 0;
}
