#include "qfusion/core/fringe_resolver.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

// Candidates are searched out to this many sigma of the prior + measurement
// spread; anything further contributes < exp(-32) to P(wrong).
constexpr double kSearchSigmas = 8.0;
// cos^2(theta) floor so the slope-dependent variance stays finite at a peak.
constexpr double kMinCos2 = 1e-12;

struct Best {
  double log_l = -1e300;
  double second = -1e300;
  double a = 0.0;
  std::int8_t branch = 0;
  std::int32_t n = 0;
};

}  // namespace

double paper_sigma_q(const AtomModel& model, const QuantumNoiseConfig& noise, double atoms) {
  if (noise.sigma_choice == SigmaChoice::Paper) return noise.paper_sigma;
  return 1.0 / (model.scale() * dm::sqrt(atoms));
}

FringeResolver::FringeResolver(const AtomModel& model, Mode mode, const QuantumNoiseConfig& noise,
                               const ResolverConfig& cfg, double atoms_nominal)
    : model_(model), mode_(mode), noise_(noise), cfg_(cfg), atoms_nominal_(atoms_nominal) {}

void FringeResolver::set_fringe(double offset, double contrast, double var_offset, double var_contrast,
                                double cov) {
  model_.set_fringe(offset, contrast);
  var_offset_ = var_offset;
  var_contrast_ = var_contrast;
  cov_fringe_ = cov;
}

double FringeResolver::signal_variance(double signal, double atoms) const {
  const double n_atoms = atoms > 0.0 ? atoms : atoms_nominal_;
  const double c = model_.contrast();
  const double x = model_.normalised(signal);
  switch (noise_.model) {
    case QuantumNoise::Acceleration: {
      const double s = paper_sigma_q(model_, noise_, n_atoms) * model_.scale() * c;
      return s * s * (1.0 - x * x);
    }
    case QuantumNoise::Projection: {
      const double y = model_.offset() + c * x;
      const double v = (1.0 - y * y) / n_atoms;
      return v > 0.0 ? v : 0.0;
    }
    case QuantumNoise::Detection:
    default: return noise_.detection_sigma * noise_.detection_sigma;
  }
}

double FringeResolver::measurement_variance(double signal, double atoms) const {
  const double noise = noise_variance(signal, atoms);
  if (var_offset_ == 0.0 && var_contrast_ == 0.0) return noise;
  // x = (S - O)/C: var(x) = (var O + x^2 var C + 2 x cov)/C^2, and a moves
  // by dx / (cos(theta) k_eff T^2).
  const double c = model_.contrast();
  const double x = model_.normalised(signal);
  double cos2 = 1.0 - x * x;
  if (cos2 < kMinCos2) cos2 = kMinCos2;
  double var_x = (var_offset_ + x * x * var_contrast_ + 2.0 * x * cov_fringe_) / (c * c);
  if (var_x < 0.0) var_x = 0.0;
  return noise + var_x / (cos2 * model_.scale() * model_.scale());
}

double FringeResolver::noise_variance(double signal, double atoms) const {
  const double n_atoms = atoms > 0.0 ? atoms : atoms_nominal_;
  const double scale2 = model_.scale() * model_.scale();
  const double c = model_.contrast();
  const double x = model_.normalised(signal);
  double cos2 = 1.0 - x * x;
  if (cos2 < kMinCos2) cos2 = kMinCos2;
  switch (noise_.model) {
    case QuantumNoise::Acceleration: {
      const double s = paper_sigma_q(model_, noise_, n_atoms);
      return s * s;
    }
    case QuantumNoise::Projection: {
      // Binomial counting: var(S/N) = (1 - y^2)/N at the fringe value y; the
      // slope dS/dphi = C cos(theta). With C = 1 and no offset this is 1/N.
      const double y = model_.offset() + c * x;
      double var_signal = (1.0 - y * y) / n_atoms;
      if (var_signal < 0.0) var_signal = 0.0;
      const double var_phase = c == 1.0 && model_.offset() == 0.0
                                   ? 1.0 / n_atoms
                                   : var_signal / (c * c * cos2);
      return var_phase / scale2;
    }
    case QuantumNoise::Detection:
    default: {
      const double sd = noise_.detection_sigma;
      return sd * sd / (c * c * cos2 * scale2);
    }
  }
}

Resolution FringeResolver::resolve(double signal, double atoms, double a_prior,
                                   double prior_var) const {
  Resolution res;
  if (!dm::is_finite(signal) || !dm::is_finite(a_prior) || !dm::is_finite(prior_var) ||
      prior_var < 0.0) {
    res.decision = hal::ShotDecision::RejectedBadReadout;
    return res;
  }
  const double x = model_.normalised(signal);
  const double theta = dm::asin(x);
  const double slope = dm::sqrt(1.0 - x * x);  // |cos(theta)|
  res.var_q = measurement_variance(signal, atoms);
  const double var_tot = prior_var + res.var_q;
  const double inv_2var = var_tot > 0.0 ? 0.5 / var_tot : 0.0;
  const double sigma_tot = dm::sqrt(var_tot);

  int half_width = cfg_.paper_search_halfwidth;
  if (mode_ == Mode::QFusion) {
    const double needed = kSearchSigmas * sigma_tot / model_.fringe_period();
    if (!(needed <= static_cast<double>(kMaxHalfWidth))) {
      res.decision = hal::ShotDecision::RejectedPriorTooWide;
      return res;
    }
    half_width = static_cast<int>(needed) + 1;
    if (half_width > kMaxHalfWidth) half_width = kMaxHalfWidth;
  }

  // Enumerate both branches around their n_hat (eq 3.3); keep the best and
  // the runner-up by likelihood (= nearest to the prior, as eq 3.4).
  Best best;
  double log_l[2 * (2 * kMaxHalfWidth + 1)];
  int count = 0;
  for_each_candidate(model_, a_prior, theta, half_width, [&](int branch, std::int32_t n, double a) {
    const double d = a - a_prior;
    const double ll = -d * d * (inv_2var > 0.0 ? inv_2var : 1.0);
    log_l[count++] = ll;
    if (ll > best.log_l) {
      best.second = best.log_l;
      best.log_l = ll;
      best.a = a;
      best.branch = static_cast<std::int8_t>(branch);
      best.n = n;
    } else if (ll > best.second) {
      best.second = ll;
    }
  });

  double others = 0.0;
  bool skipped_best = false;
  for (int i = 0; i < count; ++i) {
    if (!skipped_best && log_l[i] == best.log_l) {
      skipped_best = true;
      continue;
    }
    others += dm::exp(log_l[i] - best.log_l);
  }
  res.branch = best.branch;
  res.n = best.n;
  res.a_q = best.a;
  res.residual = best.a - a_prior;
  res.p_wrong = others / (1.0 + others);
  res.margin = best.log_l - best.second;

  if (mode_ == Mode::Paper) return res;  // eq 3.4: the nearest candidate, always

  if (slope < cfg_.min_slope) {
    res.decision = hal::ShotDecision::RejectedLowSlope;
  } else if (!(res.residual * res.residual <= cfg_.residual_sigma * cfg_.residual_sigma * var_tot)) {
    res.decision = hal::ShotDecision::RejectedResidual;
  } else if (!(res.p_wrong <= cfg_.max_p_wrong)) {
    res.decision = hal::ShotDecision::RejectedAmbiguous;
  }
  return res;
}

}  // namespace qfusion::core
