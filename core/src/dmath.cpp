// Deterministic elementary functions: argument reduction with constants split
// so the products are exact, then fixed polynomials evaluated by Horner's
// rule. Only IEEE basic operations, sqrt and exact power-of-two scaling.
#include "qfusion/core/dmath.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace qfusion::core::dm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();


// Taylor coefficients 1/k! (exactly rounded by the compiler at build time).
constexpr double inv_factorial(int k) {
  double f = 1.0;
  for (int i = 2; i <= k; ++i) f *= static_cast<double>(i);
  return 1.0 / f;
}

// asin series coefficients c_k = (2k)! / (4^k (k!)^2 (2k + 1)).
constexpr int kAsinTerms = 40;
struct AsinCoeffs {
  double c[kAsinTerms];
  constexpr AsinCoeffs() : c{} {
    double binom = 1.0;  // (2k)! / (4^k (k!)^2)
    for (int k = 0; k < kAsinTerms; ++k) {
      if (k > 0) binom *= static_cast<double>(2 * k - 1) / static_cast<double>(2 * k);
      c[k] = binom / static_cast<double>(2 * k + 1);
    }
  }
};
constexpr AsinCoeffs kAsin{};

// asin on |z| <= 0.6 by its series z + z^3 P(z^2); 40 terms reach 1e-18 there.
// The direct range reaches past 0.5 so that pi/2 - 2 asin(sqrt((1 - x)/2))
// is only used where it does not cancel.
constexpr double kAsinDirect = 0.6;
double asin_small(double z) {
  const double z2 = z * z;
  double p = kAsin.c[kAsinTerms - 1];
  for (int k = kAsinTerms - 2; k >= 1; --k) p = p * z2 + kAsin.c[k];
  return z + z * z2 * p;
}

// sin and cos of y0 + y1 (|y0| <= ~pi/4, |y1| <= ulp(y0)): Taylor to r^19 /
// r^20 (truncation < 1e-19), y1 entering to first order.
double sin_poly(double y0, double y1) {
  const double r2 = y0 * y0;
  double p = -inv_factorial(19);
  for (int k = 17; k >= 3; k -= 2) p = p * r2 + ((k / 2) % 2 ? -inv_factorial(k) : inv_factorial(k));
  return y0 + (y0 * r2 * p + y1 * (1.0 - 0.5 * r2));
}

double cos_poly(double y0, double y1) {
  const double r2 = y0 * y0;
  double p = inv_factorial(20);
  for (int k = 18; k >= 4; k -= 2) p = p * r2 + ((k / 2) % 2 ? -inv_factorial(k) : inv_factorial(k));
  // 1 - r^2/2 + r^4 p(r^2), with the large terms added last.
  const double hr2 = 0.5 * r2;
  const double w = 1.0 - hr2;
  return w + ((((1.0 - w) - hr2) + r2 * r2 * p) - y0 * y1);
}

// pi/2 in three 33-bit parts and their tails (fdlibm's __ieee754_rem_pio2):
// n * part is exact for |n| < 2^20, and each step carries its rounding error.
constexpr double kPio2_1 = 1.57079632673412561417e+00;
constexpr double kPio2_2 = 6.07710050630396597660e-11;
constexpr double kPio2_2t = 2.02226624879595063154e-21;
constexpr double kPio2_3 = 2.02226624871116645580e-21;
constexpr double kPio2_3t = 8.47842766036889956997e-32;
constexpr double kTwoOverPi = 6.36619772367581382433e-01;

// x = n pi/2 + (y0 + y1) with |y0| <= ~pi/4 as a double-double; returns n mod 4.
int reduce_half_pi(double x, double& y0, double& y1) {
  const double fn = round_half_away(x * kTwoOverPi);
  double r = x - fn * kPio2_1;  // exact
  double t = r;
  double w = fn * kPio2_2;
  r = t - w;
  w = fn * kPio2_2t - ((t - r) - w);
  t = r;
  w = fn * kPio2_3;
  r = t - w;
  w = fn * kPio2_3t - ((t - r) - w);
  y0 = r - w;
  y1 = (r - y0) - w;
  const auto ni = static_cast<std::int64_t>(fn);
  return static_cast<int>(((ni % 4) + 4) % 4);
}

constexpr double kLn2Hi = 6.93147180369123816490e-01;  // 32 bits: k * hi exact
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kInvLn2 = 1.44269504088896338700e+00;

}  // namespace

double floor(double x) { return std::floor(x); }  // exact in IEEE arithmetic

double round_half_away(double x) { return std::round(x); }  // exact in IEEE arithmetic

double exp(double x) {
  if (x != x) return x;
  if (x > 709.782712893384) return kInf;
  if (x < -745.2) return 0.0;
  const double k = round_half_away(x * kInvLn2);
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;  // |r| <= 0.347
  double p = inv_factorial(14);
  for (int i = 13; i >= 2; --i) p = p * r + inv_factorial(i);
  const double er = 1.0 + (r + r * r * p);
  return std::ldexp(er, static_cast<int>(k));  // exact scaling (gradual underflow)
}

double log(double x) {
  if (x != x || x < 0.0) return kNaN;
  if (x == 0.0) return -kInf;
  if (x == kInf) return kInf;
  int e = 0;
  double m = std::frexp(x, &e);  // x = m 2^e, m in [0.5, 1): exact
  if (m < 0.70710678118654752440) {
    m *= 2.0;
    e -= 1;
  }
  // log m = 2 atanh(f), f = (m - 1)/(m + 1), |f| <= 0.1716.
  const double f = (m - 1.0) / (m + 1.0);
  const double f2 = f * f;
  double p = 1.0 / 25.0;
  for (int k = 23; k >= 3; k -= 2) p = p * f2 + 1.0 / static_cast<double>(k);
  const double log_m = 2.0 * f + 2.0 * f * f2 * p;
  const double ed = static_cast<double>(e);
  return (ed * kLn2Hi + log_m) + ed * kLn2Lo;
}

double sin(double x) {
  if (!is_finite(x)) return kNaN;
  double y0 = 0.0, y1 = 0.0;
  switch (reduce_half_pi(x, y0, y1)) {
    case 0: return sin_poly(y0, y1);
    case 1: return cos_poly(y0, y1);
    case 2: return -sin_poly(y0, y1);
    default: return -cos_poly(y0, y1);
  }
}

double cos(double x) {
  if (!is_finite(x)) return kNaN;
  double y0 = 0.0, y1 = 0.0;
  switch (reduce_half_pi(x, y0, y1)) {
    case 0: return cos_poly(y0, y1);
    case 1: return -sin_poly(y0, y1);
    case 2: return -cos_poly(y0, y1);
    default: return sin_poly(y0, y1);
  }
}

double asin(double x) {
  if (x != x || x > 1.0 || x < -1.0) return kNaN;
  const double ax = x < 0.0 ? -x : x;
  if (ax <= kAsinDirect) return asin_small(x);
  // asin(x) = pi/2 - 2 asin(sqrt((1 - x)/2)); 1 - ax is exact for ax >= 0.5.
  // Here 2 asin(z) <= 0.93 and the result >= 0.64: no cancellation.
  constexpr double kPio2Hi = 1.57079632679489655800e+00;
  constexpr double kPio2Lo = 6.12323399573676603587e-17;
  const double z = sqrt(0.5 * (1.0 - ax));
  const double r = (kPio2Hi - 2.0 * asin_small(z)) + kPio2Lo;
  return x < 0.0 ? -r : r;
}

}  // namespace qfusion::core::dm
