#include "qfusion/sim/anti_alias.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

double AntiAliasGain::amplitude() const { return dm::sqrt(re * re + im * im); }

const char* anti_alias_error(const AntiAliasConfig& cfg) {
  if (cfg.kind == AntiAliasKind::None) return nullptr;
  if (cfg.kind != AntiAliasKind::Butterworth) return "kind: none or butterworth";
  if (cfg.order < 1 || cfg.order > 4) return "order: 1 .. 4";
  if (!(cfg.cutoff_fraction > 0.0 && cfg.cutoff_fraction <= 0.5)) return "cutoff_fraction: in (0, 0.5] of the rate";
  return nullptr;
}

AntiAliasFilter::AntiAliasFilter(const AntiAliasConfig& cfg, double rate_hz) : cfg_(cfg) {
  if (!on() || anti_alias_error(cfg) != nullptr || !(rate_hz > 0.0)) {
    cfg_.kind = AntiAliasKind::None;
    return;
  }
  cutoff_hz_ = cfg.cutoff_fraction * rate_hz;
  const int n = cfg.order;
  double sum_re = 0.0;
  for (int k = 1; k <= n; ++k) {
    const double th = dm::kPi * static_cast<double>(2 * k + n - 1) / static_cast<double>(2 * n);
    pole_re_[k - 1] = dm::cos(th);
    pole_im_[k - 1] = dm::sin(th);
    sum_re -= pole_re_[k - 1];  // |Re p_k|: every pole is in the left half plane
  }
  group_delay_s_ = sum_re / (dm::kTwoPi * cutoff_hz_);
}

AntiAliasGain AntiAliasFilter::gain(double f_hz) const {
  AntiAliasGain g{};
  if (!on()) return g;
  const double x = f_hz / cutoff_hz_;
  for (int k = 0; k < cfg_.order; ++k) {
    // (-p) / (i x - p) = -p conj(i x - p) / |i x - p|^2
    const double pr = pole_re_[k], pi = pole_im_[k];
    const double dr = -pr, di = x - pi;  // i x - p
    const double den = dr * dr + di * di;
    const double nr = -pr * dr - pi * di;  // (-p) conj(d): (-pr - i pi)(dr - i di)
    const double ni = pr * di - pi * dr;
    const double fr = nr / den, fi = ni / den;
    const double r = g.re * fr - g.im * fi;
    g.im = g.re * fi + g.im * fr;
    g.re = r;
  }
  return g;
}

}  // namespace qfusion::sim
