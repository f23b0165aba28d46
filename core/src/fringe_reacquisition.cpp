#include "qfusion/core/fringe_reacquisition.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

double abs_d(double x) { return x < 0.0 ? -x : x; }

}  // namespace

FringeReacquisition::FringeReacquisition(Mode mode, const ResolverConfig& cfg)
    : enabled_(mode == Mode::QFusion && cfg.reacquire_after > 0), cfg_(cfg) {}

bool FringeReacquisition::refuse_fit() {
  if (!enabled_ || refusal_streak_ < 2 || reacquiring_) return false;
  if (++suspect_fits_ >= kVindicate) {
    refusal_streak_ = 0;
    return false;
  }
  return true;
}

void FringeReacquisition::on_accepted() {
  refusal_streak_ = 0;
  suspect_fits_ = 0;
  reacquiring_ = false;
}

bool FringeReacquisition::add(const RefusedShot& r, double b0, double scale, const FringeResolver* resolvers,
                              double& bias_out) {
  const int k = cfg_.reacquire_after;
  streak_[static_cast<std::size_t>(refusal_streak_)] = r;
  if (++refusal_streak_ < k) return false;
  if (!search_bias(b0, scale, resolvers, bias_out)) {
    // No unique fit yet: slide the window (drop the oldest) and keep looking.
    for (int i = 1; i < k; ++i) streak_[static_cast<std::size_t>(i - 1)] = streak_[static_cast<std::size_t>(i)];
    refusal_streak_ = k - 1;
    return false;
  }
  refusal_streak_ = 0;
  reacquiring_ = true;
  return true;
}

double FringeReacquisition::fit_chi2(double b, double g, const FringeResolver* resolvers) const {
  double chi2 = 0.0;
  for (int k = 1; k < refusal_streak_; ++k) {
    const RefusedShot& s = streak_[static_cast<std::size_t>(k)];
    const FringeResolver& res = resolvers[s.channel];
    const double a = (s.a_c_raw - b) / g;
    const double th = res.model().theta(s.signal);
    double d_min = 1e300;
    FringeResolver::for_each_candidate(res.model(), a, th, 1, [&](int, std::int32_t, double a_k) {
      const double d = abs_d(a_k - a);
      if (d < d_min) d_min = d;
    });
    const double var = s.var_c / (g * g) + res.measurement_variance(s.signal, s.atoms);
    chi2 += d_min * d_min / var;
  }
  return chi2;
}

bool FringeReacquisition::search_bias(double b0, double scale, const FringeResolver* resolvers,
                                      double& bias_out) const {
  const double g = 1.0 + scale;
  const double range = cfg_.reacquire_range;
  const RefusedShot& s0 = streak_[0];
  const AtomModel& m0 = resolvers[s0.channel].model();
  const double th0 = m0.theta(s0.signal);
  const auto width = static_cast<std::int32_t>(range / m0.fringe_period()) + 2;
  double best = 1e300, second = 1e300, best_b = b0;
  FringeResolver::for_each_candidate(m0, (s0.a_c_raw - b0) / g, th0, width, [&](int, std::int32_t, double a0) {
    const double b = s0.a_c_raw - g * a0;
    if (!(abs_d(b - b0) <= range)) return;
    const double chi2 = fit_chi2(b, g, resolvers);
    if (chi2 < best) {
      second = best;
      best = chi2;
      best_b = b;
    } else if (chi2 < second) {
      second = chi2;
    }
  });
  const double shots = static_cast<double>(refusal_streak_ - 1);
  const double margin = -2.0 * dm::log(cfg_.max_p_wrong);
  if (!(best <= 4.0 * shots) || !(second - best >= margin)) return false;
  bias_out = best_b;
  return true;
}

}  // namespace qfusion::core
