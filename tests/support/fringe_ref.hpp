// Independent reference formulas for the atom-interferometer model, written
// from the paper and docs/method.md, not from core/ (tests compare the two).
#pragma once

#include <cmath>
#include <cstdint>

namespace qfusion::testsupport {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;

// Decomposition of a noise-free phase phi into (s, n):
//   s = +1: phi = theta + 2 pi n,       theta in [-pi/2, pi/2]
//   s = -1: phi = pi - theta + 2 pi n,  i.e. phi in (pi/2, 3 pi/2) + 2 pi n.
// boundary_distance is how far phi is from the nearest fringe peak/trough
// (where either answer is right), so tests can skip ambiguous points.
struct RefDecomp {
  int branch = 1;
  std::int64_t n = 0;
  double boundary_distance = 0.0;
};

inline RefDecomp ref_decompose(double phi) {
  const double k = std::floor((phi + 0.5 * kPi) / kTwoPi);
  const double r = phi - kTwoPi * k;  // in [-pi/2, 3 pi/2)
  RefDecomp d;
  d.n = static_cast<std::int64_t>(k);
  d.branch = (r <= 0.5 * kPi) ? 1 : -1;
  d.boundary_distance = std::fmin(std::fabs(r - 0.5 * kPi),
                                  std::fmin(std::fabs(r + 0.5 * kPi), std::fabs(r - 1.5 * kPi)));
  return d;
}

// Consistent inverse (header / method.md): a = (s theta + (2n + (1-s)/2) pi - phi0) / scale.
inline double ref_accel(double theta, int s, std::int64_t n, double phi0, double scale) {
  const double c = static_cast<double>(2 * n) + (s == 1 ? 0.0 : 1.0);
  return (s * theta + c * kPi - phi0) / scale;
}

// The paper's eq 3.1 exactly as printed (adds phi0 in both branches).
inline double paper_eq31_accel(double theta, int s, std::int64_t n, double phi0, double scale) {
  const double nn = static_cast<double>(n);
  if (s == 1) return (theta + 2.0 * nn * kPi + phi0) / scale;
  return -(theta - (2.0 * nn + 1.0) * kPi - phi0) / scale;
}

// The paper's eq 3.3a / 3.3b (real valued, before rounding).
inline double paper_eq33_nhat(double a_c, double theta, int s, double phi0, double scale) {
  if (s == 1) return scale / kTwoPi * a_c - (theta - phi0) / kTwoPi;
  return scale / kTwoPi * a_c + (theta - phi0) / kTwoPi - 0.5;
}

}  // namespace qfusion::testsupport
