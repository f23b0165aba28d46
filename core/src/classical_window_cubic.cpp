// The cubic window prediction (classical_window.hpp): on every segment
// [t_k, t_k+1] the acceleration is the cubic through t_k-1 .. t_k+2, and the
// segment's part of the window is integrated against g by 3-point
// Gauss-Legendre per piece (split at the apex: g linear, g L_j of degree 4,
// g prod_j (t - t_j) of degree 5, all exact). Each sample's weight collects
// from the four segments whose stencil holds it; a sample no later segment
// touches is folded into the sums at once, so the work is O(1) memory.
#include <cmath>

#include "qfusion/core/classical_window.hpp"

namespace qfusion::core {
namespace {

constexpr double kNsToS = 1e-9;

inline double sensitivity(double tau, double T) { return tau <= T ? tau : 2.0 * T - tau; }

// The four Lagrange basis weights and the node polynomial of one segment's
// stencil x[0..3] (window-relative seconds).
struct Stencil {
  double x[4];
  double inv_den[4];
  explicit Stencil(const double (&nodes)[4]) {
    for (int j = 0; j < 4; ++j) {
      x[j] = nodes[j];
      double d = 1.0;
      for (int m = 0; m < 4; ++m) {
        if (m != j) d *= nodes[j] - nodes[m];
      }
      inv_den[j] = 1.0 / d;
    }
  }
};

// Adds int_l^r g(t) L_j(t) dt to w[j] and int_l^r g(t) prod_j (t - x_j) dt to
// lever, for [l, r] inside one half of g.
void add_piece(double l, double r, double T, const Stencil& st, double (&w)[4], double& lever) {
  if (r <= l) return;
  // 3-point Gauss-Legendre on [l, r]: nodes m +- sqrt(3/5) h, weights 5/9, 8/9.
  static constexpr double kNode = 0.7745966692414834;  // sqrt(3/5)
  static constexpr double kWeight[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double m = 0.5 * (l + r), h = 0.5 * (r - l);
  const double nodes[3] = {m - kNode * h, m, m + kNode * h};
  for (int q = 0; q < 3; ++q) {
    const double t = nodes[q];
    const double gw = kWeight[q] * h * sensitivity(t, T);
    const double d[4] = {t - st.x[0], t - st.x[1], t - st.x[2], t - st.x[3]};
    w[0] += gw * d[1] * d[2] * d[3] * st.inv_den[0];
    w[1] += gw * d[0] * d[2] * d[3] * st.inv_den[1];
    w[2] += gw * d[0] * d[1] * d[3] * st.inv_den[2];
    w[3] += gw * d[0] * d[1] * d[2] * st.inv_den[3];
    lever += gw * d[0] * d[1] * d[2] * d[3];
  }
}

}  // namespace

WindowPrediction ClassicalRing::predict_cubic(hal::TimeNs t0, hal::TimeNs two_T_ns, hal::TimeNs max_gap_ns) const {
  WindowPrediction out;
  out.order = WindowOrder::Cubic;
  const std::ptrdiff_t first = last_at_or_before(t0);
  if (first < 1) {  // the stencil needs one sample before the bracketing one
    out.evicted = size_ == kCapacity;  // a full ring: that sample was dropped
    return out;
  }
  const auto i0 = static_cast<std::size_t>(first);
  // The sample closing the window, and one after it.
  std::size_t end = i0 + 1;
  while (end < size_ && at(end).t < t0 + two_T_ns) ++end;
  if (end + 1 >= size_) return out;
  for (std::size_t k = i0 - 1; k <= end + 1; ++k) {
    if (!at(k).valid) return out;
    if (k > i0 - 1 && at(k).t - at(k - 1).t > max_gap_ns) return out;
  }

  const double T = 0.5 * static_cast<double>(two_T_ns) * kNsToS;
  const double two_T = 2.0 * T;
  auto rel = [&](std::size_t k) { return static_cast<double>(at(k).t - t0) * kNsToS; };

  // w[j]: the weights of samples k - 1 + j while segment k is added.
  double w[4] = {0.0, 0.0, 0.0, 0.0};
  double accel = 0.0, wsq = 0.0, lever = 0.0;
  for (std::size_t k = i0; k < end; ++k) {
    const double nodes[4] = {rel(k - 1), rel(k), rel(k + 1), rel(k + 2)};
    const Stencil st(nodes);
    const double l = nodes[1] > 0.0 ? nodes[1] : 0.0;
    const double r = nodes[2] < two_T ? nodes[2] : two_T;
    add_piece(l, r < T ? r : T, T, st, w, lever);
    add_piece(l > T ? l : T, r, T, st, w, lever);
    // Sample k - 1 is in no later stencil.
    accel += w[0] * at(k - 1).accel;
    wsq += w[0] * w[0];
    w[0] = w[1];
    w[1] = w[2];
    w[2] = w[3];
    w[3] = 0.0;
  }
  for (int j = 0; j < 3; ++j) {
    accel += w[j] * at(end - 1 + static_cast<std::size_t>(j)).accel;
    wsq += w[j] * w[j];
  }

  const double inv_norm = 1.0 / (T * T);
  out.ok = true;
  out.accel = accel * inv_norm;
  out.weight_sq_sum = wsq * inv_norm * inv_norm;
  out.first = i0;
  out.last = end;
  out.interp_lever = lever * inv_norm;
  return out;
}

}  // namespace qfusion::core
