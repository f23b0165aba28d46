// qfusion-sim draws: the paper's Figs 3/4 single-shot draw study
// (sim/include/qfusion/sim/draws.hpp), every range with and without shot
// noise, resolved by the paper's method and by qfusion's (fresh-start and
// converged-filter priors); a table on stdout, everything in --json.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cmd_results.hpp"
#include "enum_options.hpp"
#include "qfusion/sim/json_writer.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/sim/draws.hpp"

namespace qfusion::sim::app {

namespace {

struct DrawsArgs {
  std::uint64_t seed = 1;
  std::uint64_t draws = 10000;
  std::vector<double> ranges = {10.0, 1000.0};
  std::string noise = core::to_string(AtomSensorConfig{}.noise.model);
  std::string sigma = core::to_string(AtomSensorConfig{}.noise.sigma_choice);
  double scale_factor_ppm = 0.0;
  int converged_shots = 1000;
  int bins = 80;
  std::string json;
  bool quiet = false;
};

void put_stats(JsonWriter& j, const SampleStats& s, const Histogram& h) {
  j.begin_object();
  j.field("n", s.n).field("mean", s.mean).field("std", s.std).field("p01", s.p01).field("p99", s.p99);
  j.field("min", s.min).field("max", s.max);
  j.key("hist").begin_object();
  j.array("edges", h.edges).array("counts", h.counts);
  j.field("underflow", h.underflow).field("overflow", h.overflow);
  j.end_object();
  j.end_object();
}

void put_case(JsonWriter& j, const DrawCaseResult& c) {
  j.begin_object();
  j.field("shot_noise", c.shot_noise);
  j.field("prior", to_string(c.prior));
  j.field("mode", core::to_string(c.prior == DrawPrior::Paper ? core::Mode::Paper : core::Mode::QFusion));
  j.field("prior_sigma", c.prior_sigma);
  j.field("draws", c.draws).field("accepted", c.accepted);
  j.key("decisions").begin_object();
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) {
    j.field(core::to_string(static_cast<hal::ShotDecision>(d)), c.decisions[d]);
  }
  j.end_object();
  const double acc = c.accepted > 0 ? static_cast<double>(c.accepted) : 1.0;
  j.field("wrong", c.wrong).field("wrong_rate", static_cast<double>(c.wrong) / acc);
  j.field("wrong_branch", c.wrong_branch).field("slips", c.slips);
  j.field("slip_rate", static_cast<double>(c.slips) / acc);
  j.field("max_abs_true_error_right", c.max_abs_true_error_right);
  j.key("fusion_error");
  put_stats(j, c.fusion, c.fusion_hist);
  j.key("true_error");
  put_stats(j, c.truth, c.true_hist);
  j.end_object();
}

void print_table(std::FILE* out, const std::vector<DrawStudyResult>& studies) {
  std::fprintf(out, "%-6s %-5s %-18s %6s %6s %5s | %-41s | %-41s\n", "range", "noise", "prior", "accept", "wrong",
               "slips", "fusion error a_q - a_c: mean std p1 p99", "true error a_q - a: mean std p1 p99");
  for (const DrawStudyResult& s : studies) {
    for (const DrawCaseResult& c : s.cases) {
      std::fprintf(out, "%-6g %-5s %-18s %6llu %6llu %5llu | %+.2e %.2e %+.2e %+.2e | %+.2e %.2e %+.2e %+.2e\n",
                   s.config.range, c.shot_noise ? "on" : "off", to_string(c.prior),
                   static_cast<unsigned long long>(c.accepted), static_cast<unsigned long long>(c.wrong),
                   static_cast<unsigned long long>(c.slips), c.fusion.mean, c.fusion.std, c.fusion.p01,
                   c.fusion.p99, c.truth.mean, c.truth.std, c.truth.p01, c.truth.p99);
    }
  }
}

int run_draws(const DrawsArgs& a) {
  std::vector<DrawStudyResult> studies;
  for (double range : a.ranges) {
    DrawStudyConfig cfg{};
    cfg.seed = a.seed;
    cfg.draws = a.draws;
    cfg.range = range;
    cfg.atom.noise.model = enum_of<core::QuantumNoise>(a.noise);
    cfg.atom.noise.sigma_choice = enum_of<core::SigmaChoice>(a.sigma);
    cfg.classical.scale_factor = a.scale_factor_ppm * 1e-6;
    cfg.converged_shots = a.converged_shots;
    cfg.histogram_bins = a.bins;
    studies.push_back(run_draw_study(cfg, true));
  }
  // One set of bins per quantity across every range and case, so Fig 3 and
  // Fig 4 are drawn on the same axis.
  std::vector<const std::vector<double>*> fe, te;
  for (const auto& s : studies) {
    for (const auto& c : s.cases) {
      fe.push_back(&c.fusion_error);
      te.push_back(&c.true_error);
    }
  }
  const HistogramSpan fs = pooled_span(fe);
  const HistogramSpan ts = pooled_span(te);
  for (auto& s : studies) {
    for (auto& c : s.cases) {
      c.fusion_hist = make_histogram(c.fusion_error, fs.lo, fs.hi, a.bins);
      c.true_hist = make_histogram(c.true_error, ts.lo, ts.hi, a.bins);
    }
  }

  if (!a.quiet) {
    const DrawStudyResult& s0 = studies.front();
    std::printf("qfusion-sim draws: %llu draws per range, seed %llu, noise %s (sigma_q %.3g m/s^2, %s)\n",
                static_cast<unsigned long long>(a.draws), static_cast<unsigned long long>(a.seed), a.noise.c_str(),
                s0.sigma_q, enum_of<core::SigmaChoice>(a.sigma) == core::SigmaChoice::Paper ? "the paper's 3.1e-4" : "1/(k_eff T^2 sqrt N)");
    std::printf("  classical a_c = (1 + s) a + b_const + b_gm + w: s %g ppm, b_const %.3g, sigma_gm %.3g, sigma_w %.3g m/s^2\n",
                a.scale_factor_ppm, s0.config.classical.const_bias, s0.config.classical.gm_sigma,
                s0.config.classical.white_sigma);
    std::printf("  priors: paper = raw a_c (sigma %.3g); qfusion-fresh sigma %.3g; qfusion-converged: bias sigma %.3g after %d shots\n\n",
                s0.config.classical.white_sigma, s0.fresh_prior_sigma, s0.converged_bias_sigma, a.converged_shots);
    print_table(stdout, studies);
  }

  if (!a.json.empty()) {
    JsonWriter j;
    j.begin_object();
    j.field("study", "draws").field("schema", 1);
    const DrawStudyResult& s0 = studies.front();
    j.key("config").begin_object();
    j.field("seed", a.seed).field("draws", a.draws).field("noise", core::to_string(s0.config.atom.noise.model));
    j.field("sigma_choice", a.sigma).field("sigma_q", s0.sigma_q);
    j.field("atoms", s0.config.atom.atom.atoms_nominal);
    j.field("wavelength_m", s0.config.atom.atom.wavelength_m);
    j.field("half_interrogation_s", s0.config.atom.atom.half_interrogation_s);
    j.field("fringe_period", s0.fringe_period);
    j.field("classical_white_sigma", s0.config.classical.white_sigma);
    j.field("classical_const_bias", s0.config.classical.const_bias);
    j.field("classical_gm_sigma", s0.config.classical.gm_sigma);
    j.field("classical_gm_tau_s", s0.config.classical.gm_tau_s);
    j.field("classical_scale_factor", s0.config.classical.scale_factor);
    j.field("classical_sigma", s0.classical_sigma);
    j.field("converged_shots", a.converged_shots);
    j.field("fresh_prior_sigma", s0.fresh_prior_sigma);
    j.field("converged_bias_sigma", s0.converged_bias_sigma);
    j.end_object();
    j.key("ranges").begin_array();
    for (const DrawStudyResult& s : studies) {
      j.begin_object();
      j.field("range", s.config.range);
      j.key("cases").begin_array();
      for (const DrawCaseResult& c : s.cases) put_case(j, c);
      j.end_array();
      j.end_object();
    }
    j.end_array();
    j.end_object();
    if (!j.write_file(a.json)) {
      std::fprintf(stderr, "qfusion-sim draws: cannot write %s\n", a.json.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

Subcommand add_draws_command(CLI::App& app) {
  auto a = std::make_shared<DrawsArgs>();
  CLI::App* c = app.add_subcommand(
      "draws", "Figs 3/4: single-shot draws of a ~ U(-r, r), resolved by the paper's method and qfusion's");
  c->add_option("--seed", a->seed, "Campaign seed")->capture_default_str();
  c->add_option("--draws", a->draws, "Draws per range")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{100000000}))
      ->capture_default_str();
  c->add_option("--range", a->ranges, "Half-widths r of the uniform draws [m/s^2] (repeatable)")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  c->add_option("--noise", a->noise, "Shot-noise model: accel (paper eq 3.2), projection, detection")
      ->check(is_name_of<core::QuantumNoise>())
      ->capture_default_str();
  c->add_option("--sigma", a->sigma, "sigma_q: formula 1/(k_eff T^2 sqrt N) = 6.2e-4 or the paper's 3.1e-4")
      ->check(is_name_of<core::SigmaChoice>())
      ->capture_default_str();
  c->add_option("--scale-factor-ppm", a->scale_factor_ppm, "Classical scale-factor error [ppm]")
      ->check(CLI::Range(-1e5, 1e5))
      ->capture_default_str();
  c->add_option("--converged-shots", a->converged_shots, "Age of the converged filter [1 Hz shots]")
      ->check(CLI::Range(1, 10000000))
      ->capture_default_str();
  c->add_option("--bins", a->bins, "Histogram bins")->check(CLI::Range(1, 10000))->capture_default_str();
  c->add_option("--json", a->json, "Write the results (statistics and histograms) to FILE");
  c->add_flag("--quiet", a->quiet, "Print nothing on success");
  return Subcommand{c, [a] { return run_draws(*a); }};
}

}  // namespace qfusion::sim::app
