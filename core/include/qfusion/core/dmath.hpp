// Portable, deterministic elementary functions for the fusion core.
//
// libm may pick FMA or vector variants at run time (glibc's x86-64 ifuncs) and
// differs between architectures, so its last bit is not reproducible. These
// use only +, -, *, /, sqrt and exact scaling, compiled with
// -ffp-contract=off, so x86-64, aarch64 and armhf give the same bits.
// Accuracy: within a few ulp of the correctly rounded result (tested).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace qfusion::core::dm {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 6.28318530717958647692;
inline constexpr double kHalfPi = 1.57079632679489661923;

double exp(double x);    // exact 0 below -745, +inf above 709.78
double log(double x);    // x > 0; -inf at 0, NaN below
double sin(double x);    // accurate for |x| < 1e6 (range reduction by pi/2)
double cos(double x);    // as sin
double asin(double x);   // x in [-1, 1]; NaN outside
// IEEE sqrt is correctly rounded on every target: inline it, it is hot.
inline double sqrt(double x) { return std::sqrt(x); }

inline bool is_finite(double x) {
  std::uint64_t u;
  std::memcpy(&u, &x, sizeof u);
  return (u & 0x7ff0000000000000ULL) != 0x7ff0000000000000ULL;
}
double floor(double x);
double round_half_away(double x);  // the C round()

}  // namespace qfusion::core::dm
