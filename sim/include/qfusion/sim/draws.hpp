// The single-shot draw study of the paper's Figs 3 and 4: independent draws of
// a true specific force a ~ U(-range, range), one classical reading and one
// atom shot per draw, each shot resolved by core::FringeResolver.
//
// Per draw k (all streams derived from (seed, k), so a draw does not depend on
// the range, the prior or the order of evaluation, and the two ranges and the
// with/without-shot-noise cases are paired draw by draw):
//   a     = range (2u - 1),        u ~ U[0, 1) from Stream::Truth;
//   a_c   = a + b_const + b_gm + w, one reading of sim::ClassicalSensor (its
//           Gauss-Markov bias started from the stationary law, eq 3.6-3.7);
//   S/N   = the atom shot of sim::AtomSensor at a_eff = a: with shot noise the
//           measured signal, without it the noise-free signal of the same shot;
//   (s,n) true = sim::true_fringe(model, S/N, a): the candidate nearest a.
//
// Priors (what the resolver is told about a before the shot):
//   Paper             the raw a_c, variance sigma_c^2 (eqs 3.3-3.4 as written:
//                     nearest candidate wins, nothing rejected);
//   QFusionFresh      what a fresh-start engine has at its first shot: the
//                     bias estimate is 0 and the prior variance is the initial
//                     filter's H P0 H^T + sigma_c^2 (core::BiasFilter built from
//                     sim::engine_config(): sigma_b0 = 1e-2, sigma_gm = 1e-3);
//   QFusionConverged  a filter that has run `converged_shots` 1 Hz shots: the
//                     estimate is b_hat = b + e, e ~ N(0, P_b) (Stream 16) with
//                     P_b the filter's own covariance after those shots (the
//                     covariance of a linear filter does not depend on the
//                     data, so it is computed once by running core::BiasFilter).
// Both qfusion priors go through the qfusion resolver: P(wrong) gate, post-fit
// residual check and low-slope refusal; their statistics are over the accepted
// draws, with every decision counted.
#pragma once

#include <cstdint>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/atom_sensor.hpp"
#include "qfusion/sim/classical_sensor.hpp"

namespace qfusion::sim {

enum class DrawPrior : int { Paper = 0, QFusionFresh = 1, QFusionConverged = 2 };
inline constexpr int kDrawPriors = 3;
const char* to_string(DrawPrior p);

// Stream id of the converged filter's estimation error (beyond sim::Stream).
inline constexpr std::uint64_t kDrawFilterStream = 16;

struct DrawStudyConfig {
  std::uint64_t seed = 1;
  std::uint64_t draws = 10000;
  double range = 10.0;                 // a ~ U(-range, range) [m/s^2]
  ClassicalSensorConfig classical{};   // the paper's: white 1.4e-3, b_const 1e-3, GM 1e-3 / 2000 s
  AtomSensorConfig atom{};             // noise model and sigma choice (accel, formula by default)
  core::EngineConfig qfusion_base{};   // the qfusion method (resolver gate, filter tuning)
  int converged_shots = 1000;          // filter age of the QFusionConverged prior [1 Hz shots]
  int histogram_bins = 80;
  // Histogram spans; lo >= hi: automatic (the 0.1 and 99.9 percentiles of all
  // cases pooled). Set them to share the bins between two studies.
  double fusion_hist_lo = 0.0, fusion_hist_hi = 0.0;
  double true_hist_lo = 0.0, true_hist_hi = 0.0;
};

// Mean, standard deviation (n - 1), percentiles (linear interpolation between
// order statistics, as numpy's default) and extremes of a sample.
struct SampleStats {
  std::uint64_t n = 0;
  double mean = 0.0;
  double std = 0.0;
  double p01 = 0.0;
  double p99 = 0.0;
  double min = 0.0;
  double max = 0.0;
};
SampleStats sample_stats(std::vector<double> values);  // by value: sorts its copy
double percentile_sorted(const std::vector<double>& sorted, double q);  // q in [0, 1]

struct Histogram {
  double lo = 0.0;
  double hi = 0.0;
  std::vector<double> edges;            // bins + 1 edges
  std::vector<std::uint64_t> counts;    // bins
  std::uint64_t underflow = 0;
  std::uint64_t overflow = 0;
};
Histogram make_histogram(const std::vector<double>& values, double lo, double hi, int bins);

// The span a shared histogram of several samples uses: their pooled 0.1 and
// 99.9 percentiles, widened by 5 % on each side.
struct HistogramSpan {
  double lo = -1.0;
  double hi = 1.0;
};
HistogramSpan pooled_span(const std::vector<const std::vector<double>*>& samples);

struct DrawCaseResult {
  bool shot_noise = true;
  DrawPrior prior = DrawPrior::Paper;
  double prior_sigma = 0.0;             // sigma of the prior the resolver was given (typical)
  std::uint64_t draws = 0;
  std::uint64_t decisions[static_cast<int>(hal::ShotDecision::kCount)] = {};
  std::uint64_t accepted = 0;
  std::uint64_t wrong = 0;              // accepted with (s, n) != the truth's
  std::uint64_t wrong_branch = 0;
  std::uint64_t slips = 0;              // right branch, wrong n: a_q off by whole fringes
  double max_abs_true_error_right = 0.0;  // |a_q - a| over right-(s, n) draws (numerical floor w/o noise)
  std::vector<double> fusion_error;     // a_q - a_c, accepted draws
  std::vector<double> true_error;       // a_q - a, accepted draws
  SampleStats fusion{};
  SampleStats truth{};
  Histogram fusion_hist{};
  Histogram true_hist{};
};

struct DrawStudyResult {
  DrawStudyConfig config{};
  double fringe_period = 0.0;
  double sigma_q = 0.0;                 // the atom sensor's acceleration-noise sigma
  double classical_sigma = 0.0;         // sigma of a_c - a - b_const: sqrt(sigma_w^2 + sigma_gm^2)
  double fresh_prior_sigma = 0.0;
  double converged_bias_sigma = 0.0;    // sqrt(P_b) after converged_shots
  std::vector<DrawCaseResult> cases;    // shot noise {on, off} x prior {paper, fresh, converged}
};

// The bias sigma of core::BiasFilter (configured from `filter`) after `shots`
// updates at 1 Hz with measurement variance r.
double converged_bias_sigma(const core::FilterConfig& filter, int shots, double r);

// Runs the study. Histogram edges are shared by every case of one quantity
// (spanning the 0.1 and 99.9 percentiles of all of them pooled), so the cases
// overlay; `keep_values` false drops the per-draw vectors after summarising.
DrawStudyResult run_draw_study(const DrawStudyConfig& cfg, bool keep_values = false);

}  // namespace qfusion::sim
