// Distribution helpers for statistical tests (tolerances are derived, not tuned).
#pragma once

#include <cmath>

namespace qfusion::testsupport {

// Standard normal CDF.
inline double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Two-sided standard-normal quantiles.
inline constexpr double kZ95 = 1.959963984540054;   // 95 % two-sided
inline constexpr double kZ99 = 2.5758293035489004;  // 99 % two-sided
inline constexpr double kZ999 = 3.2905267314919255; // 99.9 % two-sided

// Wilson-Hilferty approximation of the chi-square quantile with nu degrees of
// freedom at the standard-normal quantile z:
//   (X / nu)^(1/3) is approximately N(1 - 2/(9 nu), 2/(9 nu)), so
//   chi2_q(nu) ~= nu * (1 - 2/(9 nu) + z sqrt(2/(9 nu)))^3.
// Relative error well below 1e-3 for nu >= 100, far inside the test margins.
inline double chi2_quantile_wh(double nu, double z) {
  const double c = 2.0 / (9.0 * nu);
  const double b = 1.0 - c + z * std::sqrt(c);
  return nu * b * b * b;
}

struct Bounds {
  double lo;
  double hi;
};

// Two-sided bounds for the MEAN of nu/dof i.i.d. chi-square(dof) draws
// (i.e. chi2(nu) / (nu / dof)), at standard-normal quantile z.
inline Bounds mean_chi2_bounds(double nu, double dof, double z) {
  const double scale = dof / nu;
  return {chi2_quantile_wh(nu, -z) * scale, chi2_quantile_wh(nu, z) * scale};
}

}  // namespace qfusion::testsupport
