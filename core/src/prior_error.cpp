// The prior's error terms (prior_error.hpp).
#include "qfusion/core/prior_error.hpp"

namespace qfusion::core {
namespace {

constexpr double kNsToS = 1e-9;
// The quadratic model of the interpolation error under-reads fast signals:
// for a tone at f the window-weighted error variance over 1/4 F^2 E[a''^2]
// from the second differences is 1.00 at f_s/40, 1.35 at f_s/4 and 1.87 at
// f_s/2.9 (docs/method.md), so the term is doubled: honest up to f_s/3.
constexpr double kUnresolvedSafety = 2.0;
// White noise alone gives the mean of the four squared divided second
// differences around a window the expectation E = 6 sigma_eff^2 / h^4 with a
// spread of 0.92 E (neighbours correlate by -2/3 and 1/6). Only what lies
// above 3 E counts as signal: noise passes that about one window in 25, and
// the curvature it hides costs at most 3 E (h^2/8)^2 / 4 = 0.28 sigma_eff^2.
constexpr double kNoiseGuard = 3.0;

double slope(const BufferedSample& a, const BufferedSample& b) {
  return (b.accel - a.accel) / (static_cast<double>(b.t - a.t) * kNsToS);
}

// 24 times the fourth divided difference of samples k - 2 .. k + 2: a''''
// for a smooth signal (a quartic exactly).
double fourth_difference(const ClassicalRing& ring, std::size_t k) {
  double x[5], f[5];
  for (int j = 0; j < 5; ++j) {
    const BufferedSample& s = ring.at(k - 2 + static_cast<std::size_t>(j));
    x[j] = static_cast<double>(s.t - ring.at(k).t) * kNsToS;
    f[j] = s.accel;
  }
  for (int order = 1; order < 5; ++order) {
    for (int j = 4; j >= order; --j) f[j] = (f[j] - f[j - 1]) / (x[j] - x[j - order]);
  }
  return 24.0 * f[4];
}

// The cubic interpolation misses a''''/24 prod_j (t - t_j) of the signal
// (classical_window.hpp): a'''' from the fourth divided differences centred
// on the samples from the one bracketing the window's start to the one
// bracketing its end, less what white noise (70 sigma^2 / h^8: 1 + 16 + 36
// + 16 + 1) and the stamp jitter put there; the same guard and safety as
// the linear term (docs/method.md).
double unresolved_cubic(const ClassicalRing& ring, const WindowPrediction& wp, const PriorErrorInputs& in,
                        double slope_sq, double h) {
  const std::size_t n = ring.size();
  double d4_sq = 0.0;
  int centres = 0;
  for (std::size_t k = wp.first > 2 ? wp.first : 2; k <= wp.last && k + 2 < n; ++k) {
    const double d4 = fourth_difference(ring, k);
    d4_sq += d4 * d4;
    ++centres;
  }
  if (centres == 0) return 0.0;
  d4_sq /= centres;
  const double h4 = (h * h) * (h * h);
  const double h8 = h4 * h4;
  const double white = 70.0 * in.white_var / h8;
  const double jitter = 70.0 * slope_sq * in.stamp_var / h8;
  const double excess = d4_sq - kNoiseGuard * white - jitter;
  if (!(excess > 0.0)) return 0.0;
  const double lever = wp.interp_lever / 24.0;
  return kUnresolvedSafety * lever * lever * excess;
}

}  // namespace

double StampJitter::variance(double floor_s, double unknown_s) const {
  const double fl = floor_s * floor_s;
  if (n_ < kMinIntervals) return unknown_s * unknown_s > fl ? unknown_s * unknown_s : fl;
  const double v = 0.5 * var_s2_;
  return v > fl ? v : fl;
}

PriorErrorTerms window_error(const ClassicalRing& ring, const WindowPrediction& wp, const PriorErrorInputs& in) {
  PriorErrorTerms out;
  out.scale = in.scale_var * in.accel * in.accel;
  const std::size_t n = ring.size();
  if (!wp.ok || n < 2) return out;

  // Slope: mean square over the segments the window touches and one beyond
  // each side; curvature: the divided second differences centred on those
  // segments' ends (four for a window inside one segment).
  const std::size_t s0 = wp.first > 0 ? wp.first - 1 : 0;
  const std::size_t s1 = wp.last + 1 < n ? wp.last + 1 : n - 1;
  double slope_sq = 0.0, span_s = 0.0;
  int segments = 0;
  for (std::size_t k = s0; k < s1; ++k) {
    const double d = slope(ring.at(k), ring.at(k + 1));
    slope_sq += d * d;
    span_s += static_cast<double>(ring.at(k + 1).t - ring.at(k).t) * kNsToS;
    ++segments;
  }
  if (segments == 0) return out;
  slope_sq /= segments;
  out.slope_sq = slope_sq;
  out.timing = slope_sq * (in.stamp_var * wp.weight_sq_sum + in.trigger_var);
  if (wp.order == WindowOrder::Cubic) {
    out.unresolved = unresolved_cubic(ring, wp, in, slope_sq, span_s / segments);
    return out;
  }

  double d2_sq = 0.0;
  int centres = 0;
  for (std::size_t k = s0 > 0 ? s0 : 1; k <= s1 && k + 1 < n; ++k) {
    const BufferedSample& a = ring.at(k - 1);
    const BufferedSample& b = ring.at(k);
    const BufferedSample& c = ring.at(k + 1);
    const double d2 = 2.0 * (slope(b, c) - slope(a, b)) / (static_cast<double>(c.t - a.t) * kNsToS);
    d2_sq += d2 * d2;
    ++centres;
  }
  if (centres == 0) return out;
  d2_sq /= centres;
  const double h = span_s / segments;
  const double h2 = h * h;
  // The guard on the white part only: the jitter part is large exactly where
  // the signal bends (ramp corners), and what it hides there is the error.
  const double white = 6.0 * in.white_var / (h2 * h2);
  const double jitter = 6.0 * slope_sq * in.stamp_var / (h2 * h2);
  const double excess = d2_sq - kNoiseGuard * white - jitter;
  if (excess > 0.0) {
    out.unresolved = kUnresolvedSafety * 0.25 * wp.interp_lever * wp.interp_lever * excess;
  }
  return out;
}

}  // namespace qfusion::core
