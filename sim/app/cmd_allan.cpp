// qfusion-sim allan: overlapping Allan deviation of the classical and the
// fused output error on a long static run (sim/include/qfusion/sim/
// allan_study.hpp), for the paper's method and qfusion's, with the IEEE Std
// 1293 read-offs; a table on stdout, everything in --json.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cmd_results.hpp"
#include "enum_options.hpp"
#include "qfusion/sim/json_writer.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/sim/allan_study.hpp"

namespace qfusion::sim::app {

namespace {

struct AllanArgs {
  std::uint64_t seed = 1;
  double hours = 6.0;
  std::vector<std::string> modes = names_of<core::Mode>();
  std::string noise = core::to_string(AtomSensorConfig{}.noise.model);
  std::string sigma = core::to_string(AtomSensorConfig{}.noise.sigma_choice);
  std::string json;
  bool quiet = false;
  bool progress = false;
  // qfusion mode only; negative: the engine's default.
  double output_bias_tau_s = -1.0;
  bool fringe_estimate = core::FringeTrackConfig{}.estimate;
};

constexpr double kG = 9.80665;

class ProgressLine {
 public:
  ProgressLine(bool enabled, std::string label) : enabled_(enabled), label_(std::move(label)), t0_(Clock::now()) {}
  void operator()(double f) {
    if (!enabled_) return;
    const auto now = Clock::now();
    const double el = std::chrono::duration<double>(now - t0_).count();
    if (shown_ && std::chrono::duration<double>(now - last_).count() < 0.25 && f < 1.0) return;
    last_ = now;
    shown_ = true;
    const double eta = f > 0.0 ? el * (1.0 - f) / f : 0.0;
    std::fprintf(stderr, "\r%s %5.1f%%  elapsed %.1f s  ETA %.1f s   ", label_.c_str(), 100.0 * f, el, eta);
    std::fflush(stderr);
  }
  void finish() {
    if (shown_) std::fprintf(stderr, "\r%70s\r", "");
    std::fflush(stderr);
  }

 private:
  using Clock = std::chrono::steady_clock;
  bool enabled_;
  bool shown_ = false;
  std::string label_;
  Clock::time_point t0_;
  Clock::time_point last_{};
};

void put_readout(JsonWriter& j, const AllanReadout& r) {
  j.begin_object();
  j.field("white_found", r.white_found);
  j.field("vrw", r.vrw).field("vrw_per_sqrt_h", r.vrw * 60.0);
  j.field("white_tau_lo", r.white_tau_lo).field("white_tau_hi", r.white_tau_hi);
  j.field("long_white_found", r.long_white_found).field("vrw_long", r.vrw_long);
  j.field("long_white_tau_lo", r.long_white_tau_lo).field("long_white_tau_hi", r.long_white_tau_hi);
  j.field("floor_found", r.floor_found);
  j.field("adev_min", r.adev_min).field("tau_min", r.tau_min);
  j.field("bias_instability", r.bias_instability).field("bias_instability_ug", r.bias_instability / kG * 1e6);
  j.field("rrw_found", r.rrw_found).field("rrw", r.rrw);
  j.field("rrw_tau_lo", r.rrw_tau_lo).field("rrw_tau_hi", r.rrw_tau_hi);
  j.end_object();
}

void put_curve(JsonWriter& j, const AllanCurve& c, const std::vector<double>* analytic) {
  j.begin_object();
  j.field("mean", c.mean).field("samples", c.samples);
  std::vector<double> tau, adev, lo, hi, edf;
  std::vector<std::uint64_t> m;
  std::vector<std::string> noise;
  for (const AllanPoint& p : c.points) {
    tau.push_back(p.tau);
    m.push_back(p.m);
    adev.push_back(p.adev);
    lo.push_back(p.adev_lo);
    hi.push_back(p.adev_hi);
    edf.push_back(p.edf);
    noise.push_back(to_string(p.noise));
  }
  j.array("m", m).array("tau", tau).array("adev", adev).array("adev_lo", lo).array("adev_hi", hi);
  j.array("edf", edf).array("edf_noise", noise);
  if (analytic != nullptr) j.array("analytic_adev", *analytic);
  j.key("readout");
  put_readout(j, c.readout);
  j.end_object();
}

void print_readout(std::FILE* out, const char* what, const AllanCurve& c) {
  const AllanReadout& r = c.readout;
  std::fprintf(out, "  %-18s N (VRW) %s%.3e m/s/sqrt(s) = %.3e m/s/sqrt(h)", what, r.white_found ? "" : "~",
               r.vrw, r.vrw * 60.0);
  if (r.long_white_found) std::fprintf(out, ", long-tau white %.3e m/s/sqrt(s)", r.vrw_long);
  std::fprintf(out, "\n  %-18s min ADEV %.3e m/s^2 at tau %g s -> B %s %.3e m/s^2 (%.3g ug)", "", r.adev_min,
               r.tau_min, r.floor_found ? "=" : "<=", r.bias_instability, r.bias_instability / kG * 1e6);
  if (r.rrw_found) std::fprintf(out, "; K (RRW) %.3e m/s^2/sqrt(s)", r.rrw);
  std::fprintf(out, "\n");
}

int run_allan(const AllanArgs& a) {
  ScenarioConfig sc{};
  sc.seed = a.seed;
  sc.duration_s = a.hours * 3600.0;
  sc.atom.noise.model = enum_of<core::QuantumNoise>(a.noise);
  sc.atom.noise.sigma_choice = enum_of<core::SigmaChoice>(a.sigma);
  sc.truth.sigma_a = 0.0;
  const ScenarioError se = validate(sc);
  if (!se.ok) {
    std::fprintf(stderr, "qfusion-sim allan: invalid scenario: %s must be %s\n", se.field, se.rule);
    return 2;
  }
  const bool show = a.progress || (!a.quiet && isatty(STDERR_FILENO) != 0);

  struct ModeResult {
    std::string mode;
    AllanStudyResult r;
    double wall_s;
  };
  std::vector<ModeResult> results;
  for (const std::string& mode : a.modes) {
    core::EngineConfig base =
        enum_of<core::Mode>(mode) == core::Mode::Paper ? core::paper_config() : core::EngineConfig{};
    if (base.mode == core::Mode::QFusion) {
      if (a.output_bias_tau_s >= 0.0) base.filter.output_bias_tau_s = a.output_bias_tau_s;
      base.fringe.estimate = a.fringe_estimate;
    }
    ProgressLine pl(show, "qfusion-sim allan (" + mode + ", " + std::to_string(static_cast<int>(a.hours)) + " h):");
    const auto t0 = std::chrono::steady_clock::now();
    AllanStudyResult r = run_allan_study(sc, base, [&pl](double f) { pl(f); });
    pl.finish();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!r.run.engine_configured) {
      std::fprintf(stderr, "qfusion-sim allan: the engine refused its configuration (%s)\n", mode.c_str());
      return 2;
    }
    results.push_back(ModeResult{mode, std::move(r), wall});
  }

  if (results.empty()) return 2;
  // The classical error does not depend on the method (same seed, same
  // streams); it is reported once, from the first mode, and checked.
  const ModeResult& first = results[0];
  const AllanCurve& cl = first.r.classical;
  for (const ModeResult& m : results) {
    if (m.r.classical.points.size() != cl.points.size() ||
        (!cl.points.empty() && m.r.classical.points.back().avar != cl.points.back().avar)) {
      std::fprintf(stderr, "qfusion-sim allan: classical error differs between modes (a bug)\n");
      return 1;
    }
  }
  const double tau0 = first.r.tau0_s;
  const double sw = sc.classical.white_sigma;
  std::vector<double> analytic;
  for (const AllanPoint& p : cl.points) {
    analytic.push_back(std::sqrt(allan_variance_white(sw, p.m) +
                                 allan_variance_gauss_markov(sc.classical.gm_sigma, tau0, sc.classical.gm_tau_s, p.m)));
  }

  if (!a.quiet) {
    std::printf("qfusion-sim allan: static run (a = 0), %g h at %g Hz = %llu samples, seed %llu\n", a.hours,
                sc.classical.rate_hz, static_cast<unsigned long long>(cl.samples),
                static_cast<unsigned long long>(a.seed));
    std::printf("  expected classical: white N = sigma_w / sqrt(f_s) = %.3e m/s/sqrt(s); GM sigma %.3g, tau %g s "
                "(ADEV peak 0.618 sigma = %.3e at 1.89 tau)\n",
                sw / std::sqrt(sc.classical.rate_hz), sc.classical.gm_sigma, sc.classical.gm_tau_s,
                0.618 * sc.classical.gm_sigma);
    std::printf("  %10s %12s", "tau [s]", "classical");
    for (const ModeResult& m : results) std::printf(" %12s", ("fused " + m.mode).c_str());
    std::printf(" %12s\n", "analytic cl");
    for (std::size_t i = 0; i < cl.points.size(); ++i) {
      std::printf("  %10.4g %12.4e", cl.points[i].tau, cl.points[i].adev);
      for (const ModeResult& m : results) {
        std::printf(" %12.4e", i < m.r.fused.points.size() ? m.r.fused.points[i].adev : 0.0);
      }
      std::printf(" %12.4e\n", analytic[i]);
    }
    print_readout(stdout, "classical", cl);
    for (const ModeResult& m : results) print_readout(stdout, ("fused " + m.mode).c_str(), m.r.fused);
  }

  if (!a.json.empty()) {
    JsonWriter j;
    j.begin_object();
    j.field("study", "allan").field("schema", 1);
    j.key("config").begin_object();
    j.field("seed", a.seed).field("hours", a.hours).field("duration_s", sc.duration_s);
    j.field("rate_hz", sc.classical.rate_hz).field("tau0_s", tau0);
    j.field("noise", a.noise).field("sigma_choice", a.sigma);
    j.field("classical_white_sigma", sw).field("classical_const_bias", sc.classical.const_bias);
    j.field("classical_gm_sigma", sc.classical.gm_sigma).field("classical_gm_tau_s", sc.classical.gm_tau_s);
    j.field("shot_period_s", sc.atom.shot_period_s);
    j.end_object();
    j.key("expected").begin_object();
    j.field("classical_vrw", sw / std::sqrt(sc.classical.rate_hz));
    j.field("classical_gm_adev_peak", 0.6174 * sc.classical.gm_sigma);
    j.field("classical_gm_tau_peak", 1.8926 * sc.classical.gm_tau_s);
    j.field("classical_rrw", sc.classical.gm_sigma * std::sqrt(2.0 / sc.classical.gm_tau_s));
    j.end_object();
    j.key("classical");
    put_curve(j, cl, &analytic);
    j.key("modes").begin_object();
    for (const ModeResult& m : results) {
      j.key(m.mode).begin_object();
      j.field("wall_s", m.wall_s);
      j.key("fused");
      put_curve(j, m.r.fused, nullptr);
      const FringeSummary& f = m.r.run.fringe;
      j.key("shots").begin_object();
      j.field("total", f.shots).field("accepted", f.accepted).field("wrong", f.wrong).field("slips", f.slips);
      j.end_object();
      j.field("final_bias_estimate", m.r.run.final_bias_estimate);
      j.field("final_bias_truth", m.r.run.final_bias_truth);
      j.end_object();
    }
    j.end_object();
    j.end_object();
    if (!j.write_file(a.json)) {
      std::fprintf(stderr, "qfusion-sim allan: cannot write %s\n", a.json.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

Subcommand add_allan_command(CLI::App& app) {
  auto a = std::make_shared<AllanArgs>();
  CLI::App* c = app.add_subcommand(
      "allan", "Allan deviation of the classical and fused output error on a long static run (IEEE 1293 read-offs)");
  c->add_option("--seed", a->seed, "Campaign seed")->capture_default_str();
  c->add_option("--hours", a->hours, "Simulated duration [h]")->check(CLI::Range(0.01, 1000.0))->capture_default_str();
  c->add_option("--mode", a->modes, "Fusion methods to run (repeatable)")
      ->check(is_name_of<core::Mode>())
      ->capture_default_str();
  c->add_option("--noise", a->noise, "Quantum noise model: accel, projection, detection")
      ->check(is_name_of<core::QuantumNoise>())
      ->capture_default_str();
  c->add_option("--sigma", a->sigma, "sigma_q: formula or the paper's 3.1e-4")
      ->check(is_name_of<core::SigmaChoice>())
      ->capture_default_str();
  c->add_option("--json", a->json, "Write the curves and read-offs to FILE");
  c->add_option("--output-bias-tau", a->output_bias_tau_s,
                 "qfusion mode: filter.output_bias_tau_s [s], 0 = off [default: the engine's]")
      ->check(CLI::Range(0.0, 1e6));
  c->add_flag("--fringe-estimate,!--no-fringe-estimate", a->fringe_estimate,
              "qfusion mode: the online fringe offset and contrast, on or off [default: the engine's]");
  c->add_flag("--quiet", a->quiet, "Print nothing on success");
  c->add_flag("--progress", a->progress, "Show progress on stderr even when it is not a terminal");
  return Subcommand{c, [a] { return run_allan(*a); }};
}

}  // namespace qfusion::sim::app
