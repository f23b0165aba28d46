#include "qfusion/core/classical_window.hpp"

namespace qfusion::core {
namespace {

constexpr double kNsToS = 1e-9;

// Triangular sensitivity g on [0, 2T] (unnormalised: peak T).
inline double sensitivity(double tau, double T) { return tau <= T ? tau : 2.0 * T - tau; }

// Adds the contribution of [l, r] (window-relative seconds, inside one half of
// g and one interpolation segment [ta, tb]) to the weights of the segment's
// two end samples, and to the interpolation lever (integral of g (t - ta)(tb - t)).
// Simpson is exact: the integrands are at most cubic.
inline void add_piece(double l, double r, double ta, double tb, double T, double& w_a,
                      double& w_b, double& lever) {
  if (r <= l) return;
  const double m = 0.5 * (l + r);
  const double inv_len = 1.0 / (tb - ta);
  const double ul = (l - ta) * inv_len, um = (m - ta) * inv_len, ur = (r - ta) * inv_len;
  const double gl = sensitivity(l, T), gm = sensitivity(m, T), gr = sensitivity(r, T);
  const double h6 = (r - l) / 6.0;
  w_b += h6 * (gl * ul + 4.0 * gm * um + gr * ur);
  w_a += h6 * (gl * (1.0 - ul) + 4.0 * gm * (1.0 - um) + gr * (1.0 - ur));
  const double ql = (l - ta) * (tb - l), qm = (m - ta) * (tb - m), qr = (r - ta) * (tb - r);
  lever += h6 * (gl * ql + 4.0 * gm * qm + gr * qr);
}

}  // namespace

std::ptrdiff_t ClassicalRing::last_at_or_before(hal::TimeNs time) const {
  // The samples are in strictly increasing time (the engine drops any other):
  // bisect. A shot's window lies 50 ms or more behind the newest sample,
  // 200+ samples at 4 kHz, which a backward scan walked one by one.
  std::size_t lo = 0, n = size_;  // the answer + 1 lies in [lo, lo + n]
  while (n > 0) {
    const std::size_t half = n / 2;
    if (at(lo + half).t <= time) {
      lo += half + 1;
      n -= half + 1;
    } else {
      n = half;
    }
  }
  return static_cast<std::ptrdiff_t>(lo) - 1;
}

WindowPrediction ClassicalRing::predict_window(hal::TimeNs t0, hal::TimeNs two_T_ns, hal::TimeNs max_gap_ns,
                                               WindowOrder order) const {
  if (order == WindowOrder::Cubic) return predict_cubic(t0, two_T_ns, max_gap_ns);
  return predict_linear(t0, two_T_ns, max_gap_ns);
}

WindowPrediction ClassicalRing::predict_linear(hal::TimeNs t0, hal::TimeNs two_T_ns,
                                               hal::TimeNs max_gap_ns) const {
  WindowPrediction out;
  const std::ptrdiff_t first = last_at_or_before(t0);
  if (first < 0) out.evicted = evicted_before(t0);
  if (first < 0 || size_ == 0 || newest().t < t0 + two_T_ns) return out;
  const auto i0 = static_cast<std::size_t>(first);
  const double T = 0.5 * static_cast<double>(two_T_ns) * kNsToS;
  const double two_T = 2.0 * T;

  double w_cur = 0.0;  // weight of sample i, collected from both adjacent segments
  double accel = 0.0, wsq = 0.0, lever = 0.0;
  std::size_t i = i0;
  for (;; ++i) {
    const BufferedSample& a = at(i);
    if (!a.valid) return out;
    if (a.t >= t0 + two_T_ns && i > i0) break;  // a closes the window
    const BufferedSample& b = at(i + 1);
    if (b.t - a.t > max_gap_ns) return out;
    const double ta = static_cast<double>(a.t - t0) * kNsToS;
    const double tb = static_cast<double>(b.t - t0) * kNsToS;
    double w_a = 0.0, w_b = 0.0;
    const double l = ta > 0.0 ? ta : 0.0;
    const double r = tb < two_T ? tb : two_T;
    // Split at the apex of g so each piece is linear in both factors.
    add_piece(l, r < T ? r : T, ta, tb, T, w_a, w_b, lever);
    add_piece(l > T ? l : T, r, ta, tb, T, w_a, w_b, lever);
    w_cur += w_a;
    accel += w_cur * a.accel;
    wsq += w_cur * w_cur;
    w_cur = w_b;
  }
  const BufferedSample& last = at(i);
  accel += w_cur * last.accel;
  wsq += w_cur * w_cur;

  const double inv_norm = 1.0 / (T * T);  // integral of g is T^2
  out.ok = true;
  out.accel = accel * inv_norm;
  out.weight_sq_sum = wsq * inv_norm * inv_norm;
  out.first = i0;
  out.last = i;
  out.interp_lever = lever * inv_norm;
  return out;
}

WindowPrediction ClassicalRing::nearest(hal::TimeNs time, hal::TimeNs max_gap_ns) const {
  WindowPrediction out;
  if (size_ == 0) return out;
  const std::ptrdiff_t before = last_at_or_before(time);
  // The samples around time have left a full ring: the oldest one left is
  // not the nearest.
  if (before < 0 && evicted_before(time)) {
    out.evicted = true;
    return out;
  }
  std::size_t pick;
  if (before < 0) {
    pick = 0;
  } else {
    pick = static_cast<std::size_t>(before);
    if (pick + 1 < size_ && at(pick + 1).t - time < time - at(pick).t) pick += 1;
  }
  const BufferedSample& s = at(pick);
  const hal::TimeNs dist = s.t > time ? s.t - time : time - s.t;
  if (!s.valid || dist > max_gap_ns) return out;
  out.ok = true;
  out.accel = s.accel;
  out.weight_sq_sum = 1.0;
  out.first = pick;
  out.last = pick;
  return out;
}

}  // namespace qfusion::core
