#include "qfusion/sim/draws.hpp"

#include <algorithm>
#include <cmath>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/bias_filter.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/sim/rng.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

const char* to_string(DrawPrior p) {
  switch (p) {
    case DrawPrior::Paper: return "paper";
    case DrawPrior::QFusionFresh: return "qfusion-fresh";
    case DrawPrior::QFusionConverged: return "qfusion-converged";
  }
  return "?";
}

double percentile_sorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  if (sorted.size() == 1) return sorted.front();
  const double h = (static_cast<double>(sorted.size()) - 1.0) * std::clamp(q, 0.0, 1.0);
  const auto lo = static_cast<std::size_t>(h);
  if (lo + 1 >= sorted.size()) return sorted.back();
  const double f = h - static_cast<double>(lo);
  return sorted[lo] + f * (sorted[lo + 1] - sorted[lo]);
}

SampleStats sample_stats(std::vector<double> v) {
  SampleStats s{};
  s.n = v.size();
  if (v.empty()) return s;
  // Two passes (mean, then squared deviations): no cancellation.
  double sum = 0.0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  double ss = 0.0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  std::sort(v.begin(), v.end());
  s.p01 = percentile_sorted(v, 0.01);
  s.p99 = percentile_sorted(v, 0.99);
  s.min = v.front();
  s.max = v.back();
  return s;
}

Histogram make_histogram(const std::vector<double>& values, double lo, double hi, int bins) {
  Histogram h{};
  if (bins < 1) bins = 1;
  if (!(hi > lo)) {
    lo -= 0.5;
    hi += 0.5;
  }
  h.lo = lo;
  h.hi = hi;
  h.edges.resize(static_cast<std::size_t>(bins) + 1);
  for (int i = 0; i <= bins; ++i) h.edges[static_cast<std::size_t>(i)] = lo + (hi - lo) * i / bins;
  h.counts.assign(static_cast<std::size_t>(bins), 0);
  const double w = (hi - lo) / bins;
  for (double x : values) {
    if (x < lo) {
      ++h.underflow;
    } else if (x > hi) {
      ++h.overflow;
    } else {
      auto i = static_cast<std::size_t>((x - lo) / w);
      if (i >= h.counts.size()) i = h.counts.size() - 1;  // x == hi
      ++h.counts[i];
    }
  }
  return h;
}

namespace {

// core::BiasFilter after `shots` updates at 1 Hz with measurement variance r,
// predicted on to the next shot (as the engine does before forming a prior).
// The covariance of a linear filter does not depend on z, so z = 0.
core::BiasFilter aged_filter(const core::FilterConfig& filter, int shots, double r) {
  core::BiasFilter f(filter);
  for (int k = 0; k < shots; ++k) {
    f.predict(1.0);
    f.update(0.0, 0.0, r, 0.0);
  }
  f.predict(1.0);
  return f;
}

}  // namespace

double converged_bias_sigma(const core::FilterConfig& filter, int shots, double r) {
  return std::sqrt(aged_filter(filter, shots, r).bias_variance());
}

HistogramSpan pooled_span(const std::vector<const std::vector<double>*>& sets) {
  std::vector<double> all;
  for (const auto* s : sets) all.insert(all.end(), s->begin(), s->end());
  if (all.empty()) return {};
  std::sort(all.begin(), all.end());
  double lo = percentile_sorted(all, 0.001);
  double hi = percentile_sorted(all, 0.999);
  const double pad = 0.05 * (hi - lo);
  lo -= pad;
  hi += pad;
  if (!(hi > lo)) {
    const double c = lo;
    lo = c - 1e-6;
    hi = c + 1e-6;
  }
  return {lo, hi};
}

DrawStudyResult run_draw_study(const DrawStudyConfig& cfg_in, bool keep_values) {
  DrawStudyResult out{};
  out.config = cfg_in;
  DrawStudyConfig& cfg = out.config;
  cfg.atom.atom.channels = 1;

  // The engine configurations the scenario implies (sensor fields copied,
  // filter priors widened to the simulated truth), paper and qfusion.
  ScenarioConfig sc{};
  sc.classical = cfg.classical;
  sc.atom = cfg.atom;
  const core::EngineConfig paper = engine_config(sc, core::paper_config());
  const core::EngineConfig qf = engine_config(sc, cfg.qfusion_base);

  const auto& ac = cfg.atom.atom;
  const core::AtomModel model(ac.wavelength_m, ac.half_interrogation_s, ac.phi0_rad[0], ac.contrast, ac.offset);
  const core::FringeResolver paper_resolver(model, core::Mode::Paper, paper.quantum, paper.resolver,
                                            ac.atoms_nominal);
  const core::FringeResolver qf_resolver(model, core::Mode::QFusion, qf.quantum, qf.resolver, ac.atoms_nominal);

  const double var_c = qf.classical.white_sigma * qf.classical.white_sigma;
  const double sigma_q = core::paper_sigma_q(model, cfg.atom.noise, ac.atoms_nominal);
  const core::BiasFilter fresh(qf.filter);
  const core::BiasFilter conv = aged_filter(qf.filter, cfg.converged_shots, sigma_q * sigma_q + var_c);
  const double conv_sigma_b = std::sqrt(conv.bias_variance());

  out.fringe_period = model.fringe_period();
  out.sigma_q = sigma_q;
  out.classical_sigma = std::sqrt(cfg.classical.white_sigma * cfg.classical.white_sigma +
                                  cfg.classical.gm_sigma * cfg.classical.gm_sigma);
  out.fresh_prior_sigma = std::sqrt(fresh.measurement_prediction_variance(0.0) + var_c);
  out.converged_bias_sigma = conv_sigma_b;

  for (bool noise : {true, false}) {
    for (int p = 0; p < kDrawPriors; ++p) {
      DrawCaseResult c{};
      c.shot_noise = noise;
      c.prior = static_cast<DrawPrior>(p);
      c.fusion_error.reserve(static_cast<std::size_t>(cfg.draws));
      c.true_error.reserve(static_cast<std::size_t>(cfg.draws));
      out.cases.push_back(std::move(c));
    }
  }

  const hal::TimeNs period_ns = static_cast<hal::TimeNs>(dm::round_half_away(1e9 / cfg.classical.rate_hz));
  const double atoms = ac.atoms_nominal;
  for (std::uint64_t k = 0; k < cfg.draws; ++k) {
    Xoshiro256pp truth_rng(derive_seed(cfg.seed, k, Stream::Truth));
    const double a = cfg.range * (2.0 * truth_rng.uniform() - 1.0);
    ClassicalSensor cs(cfg.classical, period_ns, derive_seed(cfg.seed, k, Stream::ClassicalNoise),
                       derive_seed(cfg.seed, k, Stream::ClassicalBias));
    const ClassicalSensor::Reading rd = cs.sample(a);
    AtomSensor as(cfg.atom, derive_seed(cfg.seed, k, Stream::AtomNoise));
    ShotTruth st{};
    hal::ShotReadout ro{};
    as.measure(a, st, &ro);
    Xoshiro256pp filt_rng(derive_seed(cfg.seed, k, kDrawFilterStream));
    const double b_hat_conv = rd.bias + conv_sigma_b * filt_rng.gaussian();

    for (DrawCaseResult& c : out.cases) {
      const double signal = c.shot_noise ? st.ch[0].signal : st.ch[0].signal_clean;
      core::FringeCandidate tf{};
      if (c.shot_noise) {
        tf.branch = st.ch[0].branch;
        tf.n = st.ch[0].n;
      } else {
        tf = true_fringe(model, signal, a);
      }
      core::Resolution res{};
      switch (c.prior) {
        case DrawPrior::Paper:
          c.prior_sigma = std::sqrt(var_c);
          res = paper_resolver.resolve(signal, atoms, rd.accel, var_c);
          break;
        case DrawPrior::QFusionFresh: {
          // b_hat = 0, s_hat = 0: the prior is the raw reading.
          const double var = fresh.measurement_prediction_variance(rd.accel) + var_c;
          c.prior_sigma = std::sqrt(var);
          res = qf_resolver.resolve(signal, atoms, rd.accel, var);
          break;
        }
        case DrawPrior::QFusionConverged: {
          const double a_prior = rd.accel - b_hat_conv;
          const double var = conv.measurement_prediction_variance(a_prior) + var_c;
          c.prior_sigma = std::sqrt(var);
          res = qf_resolver.resolve(signal, atoms, a_prior, var);
          break;
        }
      }
      ++c.draws;
      const auto d = static_cast<std::size_t>(res.decision);
      if (d < static_cast<std::size_t>(hal::ShotDecision::kCount)) ++c.decisions[d];
      if (res.decision != hal::ShotDecision::Accepted) continue;
      ++c.accepted;
      const bool wrong_branch = res.branch != tf.branch;
      const bool wrong = wrong_branch || res.n != tf.n;
      if (wrong) ++c.wrong;
      if (wrong_branch) ++c.wrong_branch;
      if (wrong && !wrong_branch) ++c.slips;
      const double e_true = res.a_q - a;
      if (!wrong) c.max_abs_true_error_right = std::max(c.max_abs_true_error_right, std::fabs(e_true));
      c.fusion_error.push_back(res.a_q - rd.accel);
      c.true_error.push_back(e_true);
    }
  }

  std::vector<const std::vector<double>*> fe;
  std::vector<const std::vector<double>*> te;
  for (const DrawCaseResult& c : out.cases) {
    fe.push_back(&c.fusion_error);
    te.push_back(&c.true_error);
  }
  HistogramSpan fs = pooled_span(fe);
  HistogramSpan ts = pooled_span(te);
  if (cfg.fusion_hist_hi > cfg.fusion_hist_lo) fs = {cfg.fusion_hist_lo, cfg.fusion_hist_hi};
  if (cfg.true_hist_hi > cfg.true_hist_lo) ts = {cfg.true_hist_lo, cfg.true_hist_hi};
  for (DrawCaseResult& c : out.cases) {
    c.fusion = sample_stats(c.fusion_error);
    c.truth = sample_stats(c.true_error);
    c.fusion_hist = make_histogram(c.fusion_error, fs.lo, fs.hi, cfg.histogram_bins);
    c.true_hist = make_histogram(c.true_error, ts.lo, ts.hi, cfg.histogram_bins);
    if (!keep_values) {
      std::vector<double>().swap(c.fusion_error);
      std::vector<double>().swap(c.true_error);
    }
  }
  return out;
}

}  // namespace qfusion::sim
